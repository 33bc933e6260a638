"""Races between DELETE, resume and purge of study jobs (issue 28, findings 1 and 4), repeated.

The backend here only decides *when* a chunk comes back: its rows are the real rows of
:func:`idsice_core.mission.batch.run_chunk`, computed once per case, and each chunk is marked
running as soon as it is submitted (as a process pool's or Dask's is), so a cancel cannot
withdraw it: it comes back after its run has ended, at a random moment 1-12 ms later.

- Finding 1: a cancelled-then-resumed job said ``done`` with a chunk missing. The old run's
  late chunks were credited to the new run (the scheduler keyed chunks in flight by job, not
  by run), whose counter then reached zero early and dropped its own chunks.
- Finding 4: a purge racing a resume answered 500s (a KeyError after the directory was
  deleted) and left directories holding only ``status.json``, re-created by the resume.
"""

from __future__ import annotations

import random
import threading
import time
from concurrent.futures import Future

import pytest

from app.api import create_api_app
from app.batch import jobs as app_jobs
from app.batch.jobs import StudyJobs, studies_directory
from app.settings import Settings
from idsice_core.mission.batch import run_chunk
from idsice_core.mission.study import generate_cases, load_study
from tests.app.api_client import job_client

#: 8 cases of the sizing alone (cheap), in 4 chunks of 2 (default_chunk_size: about 4 chunks)
STUDY = {"name": "race", "axes": [{"path": "orbit.perigee_alt_km", "values": [300.0 + 25.0 * i for i in range(8)]}],
         "outputs": ["sizing.total_mass_kg", "sizing.sail_area_m2"]}
RACES = 50


class LateBackend:
    """Chunks that come back 1-12 ms after they were submitted, from a thread, whatever happens
    to their job meanwhile; their rows are the real ones (computed once per case)."""

    name = "late"
    workers = 2  # the scheduler keeps 2 x workers = 4 chunks in flight: a whole job's

    def __init__(self, study) -> None:
        table = generate_cases(study)
        self.rows = {i: run_chunk(study, [(i, u)])[0] for i, u in zip(range(study.n_cases), table.updates(range(study.n_cases)))}
        self.random = random.Random(28)

    def submit_chunk(self, study, cases):
        future: Future = Future()
        future.set_running_or_notify_cancel()  # under way: future.cancel() cannot withdraw it
        rows = [dict(self.rows[i]) for i, _ in cases]
        delay = self.random.uniform(0.001, 0.012)
        threading.Timer(delay, future.set_result, args=(rows,)).start()
        return future

    def close(self) -> None:
        pass


@pytest.fixture
def study():
    return load_study(STUDY)


@pytest.fixture
def jobs(tmp_path, monkeypatch, study):
    backend = LateBackend(study)
    monkeypatch.setattr(app_jobs, "make_backend", lambda **kwargs: backend)
    jobs = StudyJobs(tmp_path / "studies", workers=2)
    yield jobs
    jobs.close()


def _settled(jobs: StudyJobs, job_id: str, timeout_s: float = 10.0) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        status = jobs.job(job_id).status()
        with jobs._lock:
            pending = job_id in jobs._cancel
        if not pending and status["state"] not in ("queued", "running"):
            return status
        time.sleep(0.003)
    raise AssertionError(f"job {job_id} did not settle: {jobs.job(job_id).status()}")


def test_delete_then_resume_at_once_never_says_done_with_a_chunk_missing(jobs, study):
    """50 races of DELETE and one or two resumes: every job ends done, with its 8 rows in
    case order, 4 chunk files, and n_done equal to the rows on disk."""
    draw = random.Random(1)
    for race in range(RACES):
        job_id = jobs.start(study)
        time.sleep(draw.uniform(0.0, 0.01))
        jobs.cancel(job_id)
        outcomes: list[str] = []
        resumes = [threading.Thread(target=lambda: outcomes.append(jobs.resume(job_id))) for _ in range(1 + race % 2)]
        for t in resumes:
            t.start()
        for t in resumes:
            t.join()
        status = _settled(jobs, job_id)
        job = jobs.job(job_id)
        rows = job.rows()
        assert status["state"] == "done", (race, outcomes, status)
        assert [r["case"] for r in rows] == list(range(study.n_cases)), (race, status)
        assert job.finished_chunks() == set(range(job.n_chunks)) == {0, 1, 2, 3}
        assert status["n_done"] == len(rows) == study.n_cases
        assert all(r["status"] == "ok" and r["sizing.total_mass_kg"] > 0 for r in rows)


def test_done_is_written_only_when_the_disk_holds_every_chunk(jobs, study):
    """The runner's own check: a run that ends with a chunk file missing is ``interrupted``
    (resumable), not ``done``, and its resume finishes the job."""
    job_id = jobs.start(study)
    assert _settled(jobs, job_id)["state"] == "done"
    job = jobs.job(job_id)
    job.chunk_path(2).unlink()  # as a run credited with another run's chunk left it
    run = job.begin_run("test")
    assert run.todo == [2]
    summary = run.finish()
    status = job.status()
    assert summary.state == "interrupted" == status["state"] and "1 of 4 chunks missing" in status["error"]
    assert status["n_done"] == 6
    assert jobs.resume(job_id) == "queued"
    assert _settled(jobs, job_id)["state"] == "done" and len(job.rows()) == 8


def test_a_chunk_whose_rows_are_not_its_cases_is_never_written(jobs, study):
    job_id = jobs.start(study)
    _settled(jobs, job_id)
    job = jobs.job(job_id)
    run = job.begin_run("test")
    rows = job.read_chunk(1)
    with pytest.raises(ValueError, match="not its cases"):
        run.record(1, rows[:1])
    with pytest.raises(ValueError, match="not its cases"):
        run.record(0, rows)


@pytest.fixture
def client(tmp_path, monkeypatch, study):
    backend = LateBackend(study)
    monkeypatch.setattr(app_jobs, "make_backend", lambda **kwargs: backend)
    app = create_api_app(Settings(store_dir=tmp_path / "scenarios", evaluate_workers=0))
    with job_client(app) as c:
        yield c, studies_directory(app.state.settings)


def test_purge_racing_resume_answers_404_or_409_never_500_and_leaves_nothing(client):
    """50 races of a purge against one or two resumes (and a plain DELETE), in threads: every
    answer is 2xx, 404 or 409, and afterwards no job directory is left, not even one holding
    only a status.json."""
    http, directory = client
    draw = random.Random(4)
    answers: list[int] = []
    failures: list[str] = []
    for race in range(RACES):
        job_id = http.post("/api/v1/studies", json=STUDY).json()["id"]
        url = f"/api/v1/studies/{job_id}"
        time.sleep(draw.uniform(0.0, 0.008))
        calls = [lambda: http.delete(url, params={"purge": "true"}), lambda: http.post(f"{url}/resume"),
                 lambda: http.delete(url)]
        if race % 2:
            calls.append(lambda: http.post(f"{url}/resume"))
        draw.shuffle(calls)
        def call(c):
            r = c()
            answers.append(r.status_code)
            if r.status_code >= 500:
                failures.append(r.text)

        threads = [threading.Thread(target=call, args=(c,)) for c in calls]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        http.delete(url, params={"purge": "true"})  # whatever the race left, a purge removes it
    jobs = http.app.state.study_jobs
    deadline = time.monotonic() + 10
    while (jobs._cancel or jobs._active) and time.monotonic() < deadline:
        time.sleep(0.01)
    assert not jobs._cancel and not jobs._active
    assert set(answers) <= {200, 202, 204, 404, 409}, (sorted(set(answers)), failures[:3])
    assert 404 in answers  # the races did reach a job already purged
    leftovers = sorted(p.name for p in directory.iterdir()) if directory.exists() else []
    assert leftovers == [], leftovers
    assert http.get("/api/v1/studies").json() == []


def test_resume_of_a_done_job_is_409_and_of_a_purged_one_404(client):
    http, _ = client
    job_id = http.post("/api/v1/studies", json=STUDY).json()["id"]
    url = f"/api/v1/studies/{job_id}"
    deadline = time.monotonic() + 10
    while http.get(url).json()["state"] != "done" and time.monotonic() < deadline:
        time.sleep(0.01)
    r = http.post(f"{url}/resume")
    assert r.status_code == 409 and r.json()["detail"][0]["type"] == "job_done"
    assert http.delete(url, params={"purge": "true"}).status_code == 204
    assert http.post(f"{url}/resume").status_code == 404
    assert http.delete(url, params={"purge": "true"}).status_code == 404


def test_a_job_purged_while_it_is_read_from_disk_is_unknown_not_a_broken_directory(jobs, study, monkeypatch):
    """The window the attack bench found (1 resume in 80 purge races answered 500): the purge
    had forgotten the job and its rmtree removed manifest.json after the resume's check that it
    exists, before the read. The read's error is then 'not a study job directory'; the job is
    unknown (404), as it would have been a moment later."""
    job_id = jobs.start(study)
    _settled(jobs, job_id)
    with jobs._lock:
        jobs._known.pop(job_id)  # as a purge does before it removes the directory
    real = app_jobs.StudyJob

    def purged_meanwhile(path, *args, **kwargs):
        (path / "manifest.json").unlink()  # the purge's rmtree, between the check and the read
        return real(path, *args, **kwargs)

    monkeypatch.setattr(app_jobs, "StudyJob", purged_meanwhile)
    with pytest.raises(KeyError):
        jobs.job(job_id)
