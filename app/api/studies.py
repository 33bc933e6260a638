"""Batch studies as background jobs: ``/api/v1/studies``.

- ``POST /studies``: validate a study (``idsice-study/1``), queue it, answer 202 with its id.
- ``GET /studies``: every job, newest first.
- ``GET /studies/catalogue``: the outputs a study may ask for, the limits, the JSON Schema.
- ``GET /studies/{id}``: state and progress (cases done, failed, cases/s).
- ``GET /studies/{id}/results?format=json|csv``: the finished rows (in case order; partial
  while the job runs), ``offset``/``limit`` to page.
- ``DELETE /studies/{id}``: cancel (``purge=true`` also deletes its files).
- ``POST /studies/{id}/resume``: run an interrupted or cancelled job on, keeping finished cases.

Jobs run in one background thread per application (so jobs queue rather than compete),
independent of the request that started them: a client that disconnects does not stop its
job. Consecutive jobs share one backend (worker processes start once, not per job); it is
released after POOL_IDLE_S without a job, and its workers run at STUDY_NICE, below the
interactive requests. Each job lives in its own directory (:class:`app.batch.runner.StudyJob`) under
``settings.studies_dir`` (default ``studies`` beside the scenario store), written
atomically, so results survive the server; a job found ``running`` at start-up is shown as
``interrupted`` and can be resumed, and the temporary files of killed writers are removed.

The backend is chosen by the server's settings (:class:`app.settings.Settings`):
``IDSICE_STUDY_WORKERS`` (worker processes, default the number of CPUs; 1 runs in the
server process) and ``IDSICE_DASK_ADDRESS`` (``tcp://HOST:PORT`` of a Dask scheduler, or
``local``), never by the client.
"""

from __future__ import annotations

import os
import re
import shutil
import threading
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Path as PathParam, Query, Request, Response, status
from fastapi.responses import StreamingResponse

from idsice_core.study import OUTPUTS, STUDY_LIMITS, Study, study_json_schema

from app.atomic import sweep_temporaries
from app.batch import StudyJob, make_backend
from app.batch.results import csv_text

from .errors import field_error
from .models import NOT_JSON, error_responses

router = APIRouter(prefix="/studies", tags=["studies"])

JOB_ID_PATTERN = re.compile(r"^[0-9a-f]{32}$")
JobId = Annotated[str, PathParam(pattern=JOB_ID_PATTERN.pattern, description="job id (32 hexadecimal characters)")]
_ERRORS = error_responses({422: "invalid study or limit exceeded; loc names the field", **NOT_JSON})
_NO_JOB = error_responses({404: "no study job with that id"})
_ACTIVE = ("queued", "running")
#: Longest wait of a purge for the running case of its job to stop, s.
PURGE_WAIT_S = 10.0


def studies_directory(settings) -> Path:
    """Where study jobs are kept: ``settings.studies_dir``, by default ``studies`` beside the scenario store."""
    return Path(settings.studies_dir) if settings.studies_dir else Path(settings.store_dir).parent / "studies"


#: Nice levels below the server for the study worker processes: batch work yields the CPU to
#: the dashboard's requests (app.live's refine worker runs at +10) on a busy machine.
STUDY_NICE = 15
#: The study backend is kept this long after its last job, s: each worker process costs
#: ~2 CPU-s to start (imports, NRLMSIS, numba cache), more than a small study's cases.
POOL_IDLE_S = 60.0


class StudyJobs:
    """The study jobs of one application: a directory of job folders, one runner thread, and
    the backend its jobs share (created at the first job, owned by the runner thread)."""

    def __init__(self, directory: Path, *, workers: int | None = None, dask: str | None = None) -> None:
        self.directory = Path(directory)
        self.workers = workers if workers is not None else (os.cpu_count() or 1)
        self.dask = dask
        self._lock = threading.Lock()
        self._cancel: dict[str, threading.Event] = {}
        self._running: str | None = None  # the job whose run is writing its files
        self._purged: set[str] = set()  # queued or running jobs whose files are to be deleted
        self._run_ended = threading.Condition(self._lock)
        self._runner = ThreadPoolExecutor(max_workers=1, thread_name_prefix="idsice-study")
        self._backend = None
        self._last_job_end = 0.0
        self._idle_timer: threading.Timer | None = None
        sweep_temporaries(self.directory, recursive=True)  # left by writers that were killed
        self._mark_orphans()

    @classmethod
    def from_settings(cls, settings) -> "StudyJobs":
        """Jobs kept in :func:`studies_directory`, run as ``settings.study_workers`` / ``dask_address`` say."""
        return cls(studies_directory(settings), workers=settings.study_workers, dask=settings.dask_address)

    def _mark_orphans(self) -> None:
        for job_id in self.ids():
            job = self.job(job_id)
            if job.status().get("state") in _ACTIVE:
                job.mark("interrupted", error="the server stopped while the job was queued or running")

    # --- jobs --------------------------------------------------------------------------
    def ids(self) -> list[str]:
        if not self.directory.is_dir():
            return []
        return [p.name for p in self.directory.iterdir() if JOB_ID_PATTERN.fullmatch(p.name) and (p / "manifest.json").exists()]

    def path_of(self, job_id: str) -> Path:
        if not JOB_ID_PATTERN.fullmatch(job_id):
            raise KeyError(job_id)
        return self.directory / job_id

    def job(self, job_id: str) -> StudyJob:
        path = self.path_of(job_id)
        if not (path / "manifest.json").exists():
            raise KeyError(job_id)
        return StudyJob(path)

    def start(self, study: Study) -> str:
        job_id = uuid.uuid4().hex
        StudyJob(self.path_of(job_id), study)
        self._queue(job_id)
        return job_id

    def _queue(self, job_id: str) -> None:
        event = threading.Event()
        with self._lock:
            self._cancel[job_id] = event
        self.job(job_id).mark("queued")
        self._runner.submit(self._run, job_id, event)

    def _run(self, job_id: str, cancel: threading.Event) -> None:
        with self._lock:
            if job_id in self._purged:  # purged while queued: write nothing
                self._purged.discard(job_id)
                self._cancel.pop(job_id, None)
                return
            self._running = job_id
        try:
            job = self.job(job_id)
            if cancel.is_set():
                job.mark("cancelled")
                return
            try:
                if self._backend is None:
                    self._backend = make_backend(workers=self.workers, dask=self.dask, nice=STUDY_NICE)
                job.run(self._backend, cancel=cancel)
            except Exception:  # noqa: BLE001 - the runner has recorded state "failed" and the reason
                self._release_backend()  # a broken pool or a lost cluster is not reused
        except KeyError:
            pass  # purged before it ran
        finally:
            with self._lock:
                self._cancel.pop(job_id, None)
                purged = job_id in self._purged
                self._purged.discard(job_id)
            if purged:  # purged while it ran: delete what it wrote after the purge
                shutil.rmtree(self.path_of(job_id), ignore_errors=True)
            with self._lock:
                self._running = None
                self._run_ended.notify_all()
            self._last_job_end = time.monotonic()
            self._release_when_idle()

    # --- the shared backend ---------------------------------------------------------------
    def _release_backend(self) -> None:
        backend, self._backend = self._backend, None
        if backend is not None:
            backend.close()

    def _release_when_idle(self) -> None:
        """In POOL_IDLE_S, release the backend unless another job has run meanwhile."""
        def check():  # in the runner thread, so never while a job uses the backend
            if time.monotonic() - self._last_job_end >= POOL_IDLE_S:
                self._release_backend()

        def submit_check():
            try:
                self._runner.submit(check)
            except RuntimeError:  # the runner was shut down: close() releases the backend
                pass

        timer = threading.Timer(POOL_IDLE_S, submit_check)
        timer.daemon = True
        with self._lock:
            previous, self._idle_timer = self._idle_timer, timer
        if previous is not None:
            previous.cancel()
        timer.start()

    def cancel(self, job_id: str) -> None:
        with self._lock:
            event = self._cancel.get(job_id)
        if event is not None:
            event.set()
            job = self.job(job_id)
            if job.status().get("state") == "queued":
                job.mark("cancelled")

    def resume(self, job_id: str) -> None:
        state = self.job(job_id).status().get("state")
        if state in ("interrupted", "cancelled", "failed"):
            self._queue(job_id)

    def close(self, *, wait: bool = True) -> None:
        """Cancel every queued or running job of this application, stop its runner thread and
        its backend's workers (``wait=False``: in the background, once the running job stops)."""
        with self._lock:
            events = list(self._cancel.values())
            timer, self._idle_timer = self._idle_timer, None
        if timer is not None:
            timer.cancel()
        for event in events:
            event.set()
        if wait:
            self._runner.shutdown(wait=True, cancel_futures=True)
            self._release_backend()
        else:
            self._runner.shutdown(wait=False, cancel_futures=True)
            threading.Thread(target=lambda: (self._runner.shutdown(wait=True), self._release_backend()),
                             name="idsice-study-close", daemon=True).start()

    def purge(self, job_id: str) -> None:
        """Cancel the job and delete its files. A run in progress is waited for (up to
        PURGE_WAIT_S) and, if still going then, deletes its files itself when it stops, so
        nothing it writes re-creates the job's directory."""
        with self._lock:
            if job_id in self._cancel:
                self._purged.add(job_id)
        self.cancel(job_id)
        with self._lock:
            self._run_ended.wait_for(lambda: self._running != job_id, timeout=PURGE_WAIT_S)
        shutil.rmtree(self.path_of(job_id), ignore_errors=True)


_CREATE_LOCK = threading.Lock()


def get_jobs(request: Request) -> StudyJobs:
    """The application's :class:`StudyJobs`, created on first use."""
    state = request.app.state
    jobs = getattr(state, "study_jobs", None)
    if jobs is None:
        with _CREATE_LOCK:
            jobs = getattr(state, "study_jobs", None)
            if jobs is None:
                jobs = StudyJobs.from_settings(state.settings)
                state.study_jobs = jobs
    return jobs


JobsDep = Annotated[StudyJobs, Depends(get_jobs)]


def _job_or_404(jobs: StudyJobs, job_id: str) -> StudyJob:
    try:
        return jobs.job(job_id)
    except KeyError:
        raise field_error(status.HTTP_404_NOT_FOUND, ["path", "job_id"], f"no study job with id {job_id}") from None


def _describe(job_id: str, job: StudyJob) -> dict:
    info = job.status()
    return {
        "id": job_id,
        "name": job.study.name,
        "state": info.get("state", "queued"),
        "n_cases": job.n_cases,
        "n_done": info.get("n_done", 0),
        "n_failed": info.get("n_failed", 0),
        "progress": info.get("progress", 0.0),
        "cases_per_s": info.get("cases_per_s"),
        "backend": info.get("backend"),
        "error": info.get("error"),
        "created_unix": info.get("created_unix"),
        "updated_unix": info.get("updated_unix"),
        "finished_unix": info.get("finished_unix"),
        "axes": [{"path": a.path, "label": a.label or a.path} for a in job.study.axes],
        "outputs": list(job.study.outputs),
        "columns": job.study.columns(),
        "urls": {"status": f"/api/v1/studies/{job_id}", "results": f"/api/v1/studies/{job_id}/results"},
    }


# --- routes ------------------------------------------------------------------------------------
@router.post("", status_code=status.HTTP_202_ACCEPTED, responses=_ERRORS)
def start_study(study: Study, jobs: JobsDep) -> dict:
    """Validate the study and queue it; the job runs in the background. Answer: its id and status."""
    job_id = jobs.start(study)
    return _describe(job_id, jobs.job(job_id))


@router.get("")
def list_studies(jobs: JobsDep) -> list[dict]:
    """Every study job, newest first (id, name, state, progress)."""
    out = []
    for job_id in jobs.ids():
        try:
            d = _describe(job_id, jobs.job(job_id))
        except (KeyError, OSError, ValueError):
            continue
        out.append({k: d[k] for k in ("id", "name", "state", "n_cases", "n_done", "n_failed", "progress", "created_unix")})
    return sorted(out, key=lambda d: d.get("created_unix") or 0.0, reverse=True)


@router.get("/catalogue")
def catalogue() -> dict:
    """What a study may contain: the outputs (with units), the size limits and the JSON Schema."""
    return {
        "outputs": {name: {"unit": unit, "description": text} for name, (unit, text) in OUTPUTS.items()},
        "limits": dict(STUDY_LIMITS),
        "schema": study_json_schema(),
    }


@router.get("/{job_id}", responses=_NO_JOB)
def study_status(job_id: JobId, jobs: JobsDep) -> dict:
    """State (queued, running, done, cancelled, failed, interrupted) and progress of a job."""
    return _describe(job_id, _job_or_404(jobs, job_id))


#: Rows of one JSON answer unless ``limit`` says otherwise (CSV streams every row).
JSON_ROWS_DEFAULT = 100_000


@router.get("/{job_id}/results", responses={**_NO_JOB, 200: {"content": {"text/csv": {}}}})
def study_results(
    job_id: JobId,
    jobs: JobsDep,
    format: Annotated[Literal["json", "csv"], Query(description="json (columns + rows) or csv")] = "json",
    offset: Annotated[int, Query(ge=0, le=STUDY_LIMITS["cases_max"], description="first row (of the finished rows)")] = 0,
    limit: Annotated[int | None, Query(ge=1, le=STUDY_LIMITS["cases_max"],
                                       description=f"largest number of rows (JSON default {JSON_ROWS_DEFAULT}; CSV default all)")] = None,
):
    """The finished rows in case order (all of them once the job is done), paged by offset and limit."""
    job = _job_or_404(jobs, job_id)
    state = job.status().get("state")
    columns = job.study.columns()
    if format == "csv":
        def text():
            yield csv_text(columns, [])
            for rows in job.row_batches(offset, limit):
                yield csv_text(columns, rows).split("\n", 1)[1]

        return StreamingResponse(text(), media_type="text/csv", headers={
            "Content-Disposition": f'attachment; filename="study-{job_id[:12]}.csv"', "X-Study-State": str(state),
        })
    limit = JSON_ROWS_DEFAULT if limit is None else limit
    rows = job.rows(offset, limit + 1)
    more = len(rows) > limit
    rows = rows[:limit]
    return {"id": job_id, "state": state, "n_cases": job.n_cases, "offset": offset, "columns": columns,
            "rows": [[r.get(c) for c in columns] for r in rows],
            "next_offset": offset + len(rows) if more else None}


@router.delete("/{job_id}", responses={**_NO_JOB, 204: {"description": "purged: the job and its files are deleted"}})
def cancel_study(
    job_id: JobId, jobs: JobsDep,
    purge: Annotated[bool, Query(description="also delete the job's files")] = False,
):
    """Cancel a queued or running job (finished cases are kept unless ``purge``)."""
    job = _job_or_404(jobs, job_id)
    if purge:
        jobs.purge(job_id)
        return Response(status_code=status.HTTP_204_NO_CONTENT)
    jobs.cancel(job_id)
    return _describe(job_id, job)


@router.post("/{job_id}/resume", status_code=status.HTTP_202_ACCEPTED, responses=_NO_JOB)
def resume_study(job_id: JobId, jobs: JobsDep) -> dict:
    """Queue an interrupted, cancelled or failed job again; finished cases are not redone."""
    job = _job_or_404(jobs, job_id)
    jobs.resume(job_id)
    return _describe(job_id, job)
