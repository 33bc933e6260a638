"""REST batch studies (/api/v1/studies) through FastAPI's TestClient and a real uvicorn server."""

from __future__ import annotations

import csv
import io
import json
import socket
import threading
import time
from concurrent.futures import Future

import httpx
import pytest
from fastapi.testclient import TestClient

from app.batch import jobs as app_jobs
from app.api import create_api_app
from app.batch import InProcessBackend, StudyJob, default_chunk_size
from app.batch.jobs import studies_directory
from app.settings import Settings
from idsice_core.mission.batch import Case, evaluate_case, run_chunk
from idsice_core.mission.study import generate_cases, load_study
from tests.app.api_client import close_jobs, job_client
from tests.app.threaded_server import threaded_server

STUDY = {
    "name": "API study",
    "axes": [{"path": "environment.f107", "values": [110.0, 230.0]},
             {"path": "orbit.perigee_alt_km", "values": [325.0, 700.0]}],
    "outputs": ["deorbit.reentry_s", "sizing.total_mass_kg"],
}
#: 96 de-orbit cases with the solar-activity spread (four propagations each): seconds of work
LONG = {"axes": [{"path": "deorbit.mass_kg", "range": {"start": 1.5, "stop": 2.5, "num": 48}},
                 {"path": "environment.f107", "values": [120.0, 200.0]}],
        "outputs": ["deorbit.reentry_s", "deorbit.spread_reentry_s.f107_70"]}


@pytest.fixture
def settings(tmp_path, monkeypatch):
    monkeypatch.setenv("IDSICE_STUDY_WORKERS", "1")  # run jobs in the server process: fast start
    return Settings(store_dir=tmp_path / "scenarios")


@pytest.fixture
def client(settings):
    with job_client(create_api_app(settings)) as c:
        yield c


class GatedBackend(InProcessBackend):
    """The in-process backend whose chunks after the first wait until the test opens ``gate``
    (or their job is cancelled): the test acts on a job known to be running, with exactly one
    chunk done, however fast or slow the machine (no race with the scheduler)."""

    def __init__(self) -> None:
        self.gate = threading.Event()
        self.submitted = 0

    def submit_chunk(self, study, cases):
        self.submitted += 1
        if self.submitted == 1:
            return super().submit_chunk(study, cases)
        future = Future()

        def after_the_gate():
            self.gate.wait()
            if future.set_running_or_notify_cancel():  # False: cancelled while held
                try:
                    future.set_result(run_chunk(study, list(cases)))
                except Exception as exc:  # noqa: BLE001 - read by the scheduler
                    future.set_exception(exc)

        threading.Thread(target=after_the_gate, daemon=True).start()
        return future


def first_chunk_done(client, url: str) -> dict:
    """The job's status once its first chunk is written (the gated backend holds the next)."""
    return wait_for(lambda: client.get(url).json(), lambda s: s["n_done"] > 0)


@pytest.fixture
def gated(monkeypatch) -> GatedBackend:
    """The backend of the jobs of the next app: a GatedBackend."""
    backend = GatedBackend()
    monkeypatch.setattr(app_jobs, "make_backend", lambda **kwargs: backend)
    return backend


def wait_for(get, predicate, timeout_s: float = 60.0):
    deadline = time.monotonic() + timeout_s
    while True:
        status = get()
        if predicate(status) or time.monotonic() > deadline:
            return status
        time.sleep(0.05)


def finished(status: dict) -> bool:
    return status["state"] not in ("queued", "running")


def test_post_starts_a_job_and_results_match_single_evaluation(client):
    r = client.post("/api/v1/studies", json=STUDY)
    assert r.status_code == 202, r.text
    job = r.json()
    assert len(job["id"]) == 32 and job["state"] in ("queued", "running", "done") and job["n_cases"] == 4
    status = wait_for(lambda: client.get(job["urls"]["status"]).json(), finished)
    assert status["state"] == "done" and status["n_done"] == 4 and status["n_failed"] == 2 and status["progress"] == 1.0
    assert status["backend"] == "inprocess" and status["cases_per_s"] > 0
    assert any(s["id"] == job["id"] for s in client.get("/api/v1/studies").json())

    body = client.get(job["urls"]["results"]).json()
    study = load_study(STUDY)
    assert body["columns"] == study.columns() and body["state"] == "done" and len(body["rows"]) == 4
    table = generate_cases(study)
    for values in body["rows"]:
        row = dict(zip(body["columns"], values))
        ref = evaluate_case(study, Case(row["case"], table.case_values(row["case"])))
        assert row["status"] == ref["status"] and row["error"] == ref["error"]
        if ref["status"] == "ok":
            assert abs(row["deorbit.reentry_s"] / ref["deorbit.reentry_s"] - 1.0) < 5e-3
            assert row["sizing.total_mass_kg"] == ref["sizing.total_mass_kg"] == pytest.approx(2.0 + 4 * 1420 * 7.5e-6 * 16.0, rel=1e-12)
        else:
            assert row["orbit.perigee_alt_km"] == 700.0 and row["deorbit.reentry_s"] is None

    r = client.get(job["urls"]["results"], params={"format": "csv"})
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(r.text)))
    assert [float(x["deorbit.reentry_s"]) if x["deorbit.reentry_s"] else None for x in rows] == \
        [dict(zip(body["columns"], v))["deorbit.reentry_s"] for v in body["rows"]]
    page = client.get(job["urls"]["results"], params={"offset": 1, "limit": 2}).json()
    assert [v[0] for v in page["rows"]] == [1, 2] and page["next_offset"] == 3
    last = client.get(job["urls"]["results"], params={"offset": 3, "limit": 2}).json()
    assert [v[0] for v in last["rows"]] == [3] and last["next_offset"] is None
    assert body["next_offset"] is None
    r = client.get(job["urls"]["results"], params={"format": "csv", "offset": 2})
    assert [int(x["case"]) for x in csv.DictReader(io.StringIO(r.text))] == [2, 3]


@pytest.mark.parametrize("body, path, expect", [
    ({**STUDY, "axes": "f107"}, "axes", "valid list"),
    ({**STUDY, "design": {"kind": "random", "samples": 0}}, "design.samples", "greater than or equal to 1"),
    ({**STUDY, "sweep": True}, "sweep", "Extra inputs"),
    ({**STUDY, "axes": [{"path": "environment.f10_7", "values": [100]}]}, "axes.0.path", "valid: atmosphere, space_weather"),
    ({**STUDY, "axes": []}, "axes", "at least one axis"),
    ({**STUDY, "axes": [{"path": "deorbit.mass_kg", "range": {"start": 1, "stop": 3, "num": 1001}},
                        {"path": "deorbit.area_m2", "range": {"start": 10, "stop": 90, "num": 1000}}]},
     "axes", "the limit cases_max is 1000000"),
    ({**STUDY, "axes": [{"path": "deorbit.mass_kg", "values": [0.0]}]}, "axes.0.values.0", "greater than 0"),
    # found by fuzzing: booleans and numeric strings were taken as numbers
    ({**STUDY, "axes": [{"path": "deorbit.mass_kg", "range": {"start": 1, "stop": 3, "num": True}}]}, "axes.0.range.num", "valid integer"),
    ({**STUDY, "axes": [{"path": "deorbit.mass_kg", "range": {"start": "1", "stop": 3, "num": 2}}]}, "axes.0.range.start", "valid number"),
    ({**STUDY, "axes": [{"path": "deorbit.mass_kg", "values": [False]}]}, "axes.0.values.0", "valid number"),
    ({**STUDY, "design": {"kind": "random", "samples": 4, "seed": True}}, "design.seed", "valid integer"),
])
def test_invalid_studies_answer_422_naming_the_field(client, body, path, expect):
    r = client.post("/api/v1/studies", json=body)
    assert r.status_code == 422, r.text
    item = r.json()["detail"][0]
    assert item["loc"][0] == "body" and item["path"] == path and expect in item["msg"]
    assert client.get("/api/v1/studies").json() == []  # nothing was queued


def test_unknown_and_malformed_ids_and_queries(client):
    missing = "0" * 32
    assert client.get(f"/api/v1/studies/{missing}").status_code == 404
    assert client.get(f"/api/v1/studies/{missing}/results").status_code == 404
    assert client.delete(f"/api/v1/studies/{missing}").status_code == 404
    r = client.get("/api/v1/studies/../../etc")
    assert r.status_code in (404, 422)
    r = client.get("/api/v1/studies/not-an-id")
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "job_id"
    job = client.post("/api/v1/studies", json=STUDY).json()
    r = client.get(job["urls"]["results"], params={"format": "xml"})
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "format"
    r = client.get(job["urls"]["results"], params={"fmt": "csv"})
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "fmt"


def test_openapi_documents_every_answer_of_the_job_routes(client):
    """Found by fuzzing: DELETE with purge answers 204, which the schema did not list, and the
    404s had no body schema; a study sent as another media type is a 415 at its Content-Type."""
    paths = client.get("/openapi.json").json()["paths"]
    error_body = {"$ref": "#/components/schemas/ErrorOut"}
    assert "204" in paths["/api/v1/studies/{job_id}"]["delete"]["responses"]
    for path, method in [("/api/v1/studies/{job_id}", "get"), ("/api/v1/studies/{job_id}", "delete"),
                         ("/api/v1/studies/{job_id}/results", "get"), ("/api/v1/studies/{job_id}/resume", "post")]:
        assert paths[path][method]["responses"]["404"]["content"]["application/json"]["schema"] == error_body
    assert paths["/api/v1/studies"]["post"]["responses"]["415"]["content"]["application/json"]["schema"] == error_body
    r = client.post("/api/v1/studies", content=json.dumps(STUDY), headers={"content-type": "text/plain"})
    assert r.status_code == 415 and r.json()["detail"][0]["loc"] == ["header", "content-type"]
    job_id = client.post("/api/v1/studies", json=STUDY).json()["id"]
    assert client.delete(f"/api/v1/studies/{job_id}", params={"purge": "true"}).status_code == 204
    assert client.get(f"/api/v1/studies/{job_id}").status_code == 404


def test_catalogue_lists_outputs_and_limits(client):
    body = client.get("/api/v1/studies/catalogue").json()
    assert body["outputs"]["deorbit.reentry_s"]["unit"] == "s"
    assert body["limits"]["cases_max"] == 1_000_000
    assert body["schema"]["title"] == "IDSICE study (idsice-study/1)"
    assert body["display_units"]["s"] == {"s": 1.0, "min": 60.0, "h": 3600.0, "days": 86400.0}
    assert body["display_units"]["days"]["h"] == pytest.approx(1 / 24)


def test_a_job_gives_back_its_study_file_with_linked_axes(client):
    """What the study page shows as a loaded job's settings: the study as stored, whole."""
    linked = {**STUDY, "base": {"deorbit": {"mass_kg": 2.5}},
              "axes": [{"path": "environment.f107", "values": [70.0, 150.0], "linked": ["environment.f107a"]}],
              "design": {"kind": "grid"}}
    job = client.post("/api/v1/studies", json=linked).json()
    assert job["columns"][3:5] == ["environment.f107", "environment.f107a"]
    got = client.get(f"/api/v1/studies/{job['id']}/study")
    assert got.status_code == 200, got.text
    study = got.json()
    assert study == load_study(linked).to_json_dict()
    assert study["axes"][0]["linked"] == ["environment.f107a"] and study["base"]["deorbit"]["mass_kg"] == 2.5
    assert client.get(f"/api/v1/studies/{'0' * 32}/study").status_code == 404


def test_delete_cancels_and_resume_finishes_without_redoing_cases(gated, client, settings):
    job = client.post("/api/v1/studies", json=LONG).json()
    url = job["urls"]["status"]
    first_chunk_done(client, url)  # held after its first chunk (24 of the 96 cases)
    r = client.delete(url)
    assert r.status_code == 200
    status = wait_for(lambda: client.get(url).json(), finished)
    assert status["state"] == "cancelled" and status["n_done"] == 24 == default_chunk_size(load_study(LONG))
    partial = client.get(job["urls"]["results"]).json()
    assert partial["state"] == "cancelled" and len(partial["rows"]) == status["n_done"]

    chunks = studies_directory(settings) / job["id"] / "chunks"
    before = {p.name: p.stat().st_mtime_ns for p in chunks.glob("c*.json")}
    assert sorted(before) == ["c0000000.json"]
    gated.gate.set()
    r = client.post(f"{url}/resume")
    assert r.status_code == 202
    status = wait_for(lambda: client.get(url).json(), finished)
    assert status["state"] == "done" and status["n_done"] == 96 and status["n_failed"] == 0
    after = {p.name: p.stat().st_mtime_ns for p in chunks.glob("c*.json")}
    assert all(after[name] == stamp for name, stamp in before.items())
    rows = client.get(job["urls"]["results"]).json()["rows"]
    assert [v[0] for v in rows] == list(range(96))
    # heavier and weaker solar activity: longer re-entries, every case
    cols = client.get(url).json()["columns"]
    for v in rows:
        row = dict(zip(cols, v))
        assert row["deorbit.spread_reentry_s.f107_70"] > row["deorbit.reentry_s"] > 3600.0

    assert client.delete(url, params={"purge": "true"}).status_code == 204
    assert client.get(url).status_code == 404


def test_purge_of_a_running_or_queued_job_leaves_no_files(gated, client, settings, monkeypatch):
    """Found by fuzzing: a purge while the job ran deleted its directory, and the runner's next
    writes (status, chunks) made it again, without a manifest: files no listing shows."""
    monkeypatch.setattr(app_jobs, "MAX_ACTIVE_JOBS", 1)  # the second job waits for the first
    directory = studies_directory(settings)
    running = client.post("/api/v1/studies", json=LONG).json()
    first_chunk_done(client, running["urls"]["status"])  # held after its first chunk: running until cancelled
    queued = client.post("/api/v1/studies", json=STUDY).json()  # behind the running one
    assert client.get(queued["urls"]["status"]).json()["state"] == "queued"
    assert client.get(running["urls"]["status"]).json()["state"] == "running"
    for job in (queued, running):
        assert client.delete(job["urls"]["status"], params={"purge": "true"}).status_code == 204
        assert not (directory / job["id"]).exists()
    gated.gate.set()
    last = client.post("/api/v1/studies", json=STUDY).json()  # after the purges, a new job runs:
    assert wait_for(lambda: client.get(last["urls"]["status"]).json(), finished)["state"] == "done"
    assert sorted(p.name for p in directory.iterdir()) == [last["id"]]  # nothing came back
    assert [s["id"] for s in client.get("/api/v1/studies").json()] == [last["id"]]


def test_a_job_found_running_after_a_restart_is_interrupted_and_resumable(settings):
    directory = studies_directory(settings)
    job_id = "ab" * 16
    job = StudyJob(directory / job_id, load_study(STUDY))
    job.mark("running")  # as left by a server that stopped mid-run
    app = create_api_app(settings)
    with TestClient(app, base_url="http://127.0.0.1") as client:
        status = client.get(f"/api/v1/studies/{job_id}").json()
        assert status["state"] == "interrupted" and "server stopped" in status["error"]
        client.post(f"/api/v1/studies/{job_id}/resume")
        status = wait_for(lambda: client.get(f"/api/v1/studies/{job_id}").json(), finished)
        assert status["state"] == "done" and status["n_done"] == 4
    app.state.study_jobs.close()


@pytest.fixture
def live_server(settings):
    """A real uvicorn server on 127.0.0.1 (random port) in a thread."""
    app = create_api_app(settings)
    try:
        with threaded_server(app) as address:
            yield address
    finally:
        close_jobs(app)


def test_a_job_survives_its_client_disconnecting(live_server):
    base, port = live_server
    body = json.dumps(STUDY).encode()
    request = (f"POST /api/v1/studies HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\n"
               f"Content-Length: {len(body)}\r\nConnection: close\r\n\r\n").encode() + body
    with socket.create_connection(("127.0.0.1", port), timeout=5) as raw:
        raw.sendall(request)
        # hang up at once, without reading the answer
    with httpx.Client(base_url=base, timeout=10) as http:
        jobs = wait_for(lambda: http.get("/api/v1/studies").json(), lambda js: len(js) == 1, timeout_s=20)
        assert len(jobs) == 1
        url = f"/api/v1/studies/{jobs[0]['id']}"
        status = wait_for(lambda: http.get(url).json(), finished)
        assert status["state"] == "done" and status["n_done"] == 4 and status["n_failed"] == 2
        rows = http.get(f"{url}/results").json()["rows"]
        assert len(rows) == 4 and rows[0][1] == "ok" and rows[0][5] > 3600.0


def test_a_done_job_s_results_are_encoded_once_and_every_download_is_the_same(client, monkeypatch):
    """Issue 28's downloads attack: a done job's answer is kept encoded; the next downloads of
    the same rows read no chunk file and are byte for byte the first; other rows, and a purged
    job (404), are not served from memory."""
    job = client.post("/api/v1/studies", json=STUDY).json()
    assert wait_for(lambda: client.get(job["urls"]["status"]).json(), finished)["state"] == "done"
    reads = []
    real = StudyJob.read_chunk
    monkeypatch.setattr(StudyJob, "read_chunk", lambda self, chunk_id: reads.append(chunk_id) or real(self, chunk_id))
    first = {fmt: client.get(job["urls"]["results"], params={"format": fmt}).content for fmt in ("csv", "ndjson", "json")}
    read_first = len(reads)
    again = {fmt: client.get(job["urls"]["results"], params={"format": fmt}).content for fmt in ("csv", "ndjson", "json")}
    assert read_first > 0 and len(reads) == read_first  # the second round read nothing from disk
    assert again == first
    page = client.get(job["urls"]["results"], params={"format": "csv", "offset": 2})
    assert len(reads) > read_first and [int(x["case"]) for x in csv.DictReader(io.StringIO(page.text))] == [2, 3]
    assert client.delete(job["urls"]["status"], params={"purge": "true"}).status_code == 204
    assert client.get(job["urls"]["results"], params={"format": "csv"}).status_code == 404
    assert not client.app.state.download_cache._items  # the purged job's answers forgotten
