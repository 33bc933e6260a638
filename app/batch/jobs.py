"""Study jobs of one application: a directory of job folders, one scheduler thread, one backend.

Jobs run in one background thread per application, independent of the request that started
them: a client that disconnects does not stop its job. The thread is a fair scheduler (issue
17): every admitted job (at most MAX_ACTIVE_JOBS at once, the others wait in order) has its
chunks submitted to the shared backend round robin, one chunk of each job in turn, with at
most 2 x the backend's workers chunks in flight. A 1-case study submitted behind a 100k one
is therefore done after at most a few of the big one's chunks, not after all of them
(``events`` records the order, for the tests). Consecutive jobs share one backend (worker
processes start once, not per job); it is released after POOL_IDLE_S without a job, and its
workers run at STUDY_NICE, below the interactive requests. Each job lives in its own
directory (:class:`app.batch.runner.StudyJob`) under ``settings.studies_dir`` (default
``studies`` beside the scenario store), written atomically, so results survive the server; a
job found ``running`` at start-up is shown as ``interrupted`` and can be resumed, and the
temporary files of killed writers are removed.

The backend is chosen by the server's settings (:class:`app.settings.Settings`):
``IDSICE_STUDY_WORKERS`` (worker processes, default the number of CPUs; 1 runs in the
server process) and ``IDSICE_DASK_ADDRESS`` (``tcp://HOST:PORT`` of a Dask scheduler, or
``local``), never by the client. The routes are in :mod:`app.api.studies`.
"""

from __future__ import annotations

import logging
import os
import re
import shutil
import threading
import time
import uuid
from collections import deque
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass
from pathlib import Path

from app.batch.quotas import ACTIVE_STATES as _ACTIVE, check_study_quotas
from app.storage.atomic import sweep_temporaries
from app.batch import StudyJob, make_backend
from app.batch.runner import JobDirectoryError, JobRun
from idsice_core.mission.study import Study

logger = logging.getLogger(__name__)

JOB_ID_PATTERN = re.compile(r"^[0-9a-f]{32}$")
#: Longest wait of a purge for the running case of its job to stop, s.
PURGE_WAIT_S = 10.0
#: Jobs whose chunks are interleaved at once; later ones wait, in order.
MAX_ACTIVE_JOBS = 16
#: Scheduler events kept in StudyJobs.events.
EVENTS_KEPT = 10_000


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
    """The study jobs of one application: a directory of job folders, one scheduler thread,
    and the backend its jobs share (created at the first job, owned by the scheduler thread)."""

    def __init__(self, directory: Path, *, workers: int | None = None, dask: str | None = None, quotas: dict | None = None) -> None:
        self.directory = Path(directory)
        #: Settings' storage limits: studies_max_count, study_max_bytes, studies_max_bytes (None: none)
        self.quotas = quotas or {}
        self.workers = workers if workers is not None else (os.cpu_count() or 1)
        self.dask = dask
        self._lock = threading.Lock()
        self._changed = threading.Condition(self._lock)  # notified when a job is queued, stops or is purged
        self._cancel: dict[str, threading.Event] = {}  # queued or admitted job -> its cancel event
        self._waiting: deque[str] = deque()  # queued jobs, not yet admitted, in order
        self._active: dict[str, _Active] = {}  # admitted jobs
        self._purged: set[str] = set()  # queued or running jobs whose files are to be deleted
        self._resume_after: set[str] = set()  # jobs being cancelled that a resume asked to run again
        self._controls: dict[str, threading.Lock] = {}  # job id -> the lock its resume, cancel and purge take
        self._known: dict[str, StudyJob] = {}  # job id -> its StudyJob, read once
        self._closing = False
        self._thread: threading.Thread | None = None
        self._wakeup: Future = Future()  # set to wake the scheduler while it waits for chunks
        self._backend = None
        self._backend_broken = False
        # the backend's chunks: future -> (the run that submitted it, chunk id). Keyed by the run, not
        # the job: a chunk of a cancelled run that comes back after its job was resumed belongs to no
        # live run and is dropped (issue 28, finding 1: it was credited to the new run).
        self._inflight: dict[Future, tuple[_Active, int]] = {}
        self._served = 0  # chunks submitted so far (the round robin's clock)
        self._last_job_end = time.monotonic()
        #: ("admitted" | "chunk" | "finished", job id, chunk id or state), in the scheduler's order
        self.events: deque[tuple[str, str, object]] = deque(maxlen=EVENTS_KEPT)
        sweep_temporaries(self.directory, recursive=True)  # left by writers that were killed
        self._mark_orphans()

    @classmethod
    def from_settings(cls, settings) -> "StudyJobs":
        """Jobs kept in :func:`studies_directory`, run as ``settings.study_workers`` / ``dask_address`` say."""
        quotas = {k: getattr(settings, k) for k in ("studies_max_count", "study_max_bytes", "studies_max_bytes")}
        return cls(studies_directory(settings), workers=settings.study_workers, dask=settings.dask_address, quotas=quotas)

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
        """The job (its study read from disk once per server: every status, list and purge
        after that uses the same object)."""
        path = self.path_of(job_id)
        if not (path / "manifest.json").exists():
            with self._lock:
                self._known.pop(job_id, None)
            raise KeyError(job_id)
        with self._lock:
            job = self._known.get(job_id)
        if job is None:
            try:
                job = StudyJob(path)
            except (FileNotFoundError, JobDirectoryError):
                if not (path / "manifest.json").exists():  # purged between the check and the read
                    raise KeyError(job_id) from None
                raise
            with self._lock:
                self._known[job_id] = job
        return job

    def owned(self, owner: str | None) -> list[str]:
        """The ids of the jobs of ``owner`` (None: every job: a server without keys)."""
        ids = self.ids()
        if owner is None:
            return ids
        out = []
        for job_id in ids:
            try:
                if self.job(job_id).owner == owner:
                    out.append(job_id)
            except (KeyError, OSError, RuntimeError, ValueError):
                continue
        return out

    def check_quotas(self, study: Study, owner: str | None = None) -> None:
        """Raise :class:`StorageLimit` if one more job of ``study`` would pass a limit of the
        settings (:func:`app.batch.quotas.check_study_quotas`)."""
        check_study_quotas(self, study, owner)

    def start(self, study: Study, owner: str | None = None) -> str:
        """Create the job's directory (owned by ``owner``, an access key's id) and queue it;
        nothing is left behind if a write fails (a full disk: the OSError is raised, the
        half-made directory removed)."""
        self.check_quotas(study, owner)
        job_id = uuid.uuid4().hex
        try:
            job = StudyJob(self.path_of(job_id), study, owner=owner)
        except BaseException:
            shutil.rmtree(self.path_of(job_id), ignore_errors=True)
            raise
        with self._lock:
            self._known[job_id] = job
        self._queue(job_id)
        return job_id

    def _queue(self, job_id: str) -> None:
        event = threading.Event()
        self.job(job_id).mark("queued")
        with self._lock:
            if self._closing:
                raise RuntimeError("the study jobs are closing")
            self._cancel[job_id] = event
            self._waiting.append(job_id)
            if self._thread is None:
                self._thread = threading.Thread(target=self._schedule, name="idsice-study-scheduler", daemon=True)
                self._thread.start()
            self._wake_locked()

    def _wake_locked(self) -> None:
        self._changed.notify_all()
        if not self._wakeup.done():
            self._wakeup.set_result(None)

    # --- the scheduler thread ------------------------------------------------------------
    def _schedule(self) -> None:
        """Admit queued jobs, submit their chunks round robin, write what comes back; until close()."""
        while True:
            with self._lock:
                if self._closing and not self._inflight:
                    return
                if not self._waiting and not self._active and not self._inflight:
                    idle_s = POOL_IDLE_S - (time.monotonic() - self._last_job_end)
                    if self._backend is not None and idle_s <= 0:
                        backend, self._backend = self._backend, None
                    else:
                        self._changed.wait(idle_s if self._backend is not None else None)
                        continue
                else:
                    backend = None
                if self._wakeup.done():
                    self._wakeup = Future()
                wakeup = self._wakeup
            if backend is not None:  # idle for POOL_IDLE_S: its workers go
                backend.close()
                continue
            try:
                self._admit()
                self._stop_cancelled()
                self._fill()
                if self._inflight:
                    done, _ = wait([*self._inflight, wakeup], return_when=FIRST_COMPLETED)
                    for future in done:
                        if future is not wakeup:
                            self._collect(future)
                self._release_if_broken()
            except Exception as exc:  # noqa: BLE001 - a fault of the scheduler itself: its jobs fail, it goes on
                logger.exception("the study scheduler failed; its running jobs are marked failed")
                self._backend_broken = True
                for active in list(self._active.values()):
                    self._end(active.job_id, active, None, error=exc)

    def _admit(self) -> None:
        """Start the runs of queued jobs while fewer than MAX_ACTIVE_JOBS run."""
        while True:
            with self._lock:
                if self._closing or not self._waiting or len(self._active) >= MAX_ACTIVE_JOBS:
                    return
                job_id = self._waiting.popleft()
                purged = job_id in self._purged
                cancel = self._cancel.get(job_id)
            if purged or cancel is None or cancel.is_set():
                self._end(job_id, None, "cancelled")
                continue
            try:
                job = self.job(job_id)
                backend = self._get_backend()
                run = job.begin_run(getattr(backend, "name", str(backend)))
            except KeyError:  # purged before it ran
                self._end(job_id, None, None)
                continue
            except Exception as exc:  # noqa: BLE001 - a backend that cannot start, a full disk
                self._fail(job_id, exc)
                continue
            active = _Active(job_id, run, cancel, deque(run.todo))
            with self._lock:
                self._active[job_id] = active
            self.events.append(("admitted", job_id, len(run.todo)))
            if not run.todo:  # every chunk was done before (a resumed job)
                self._end(job_id, active, "done")

    def _get_backend(self):
        if self._backend is None:
            self._backend = make_backend(workers=self.workers, dask=self.dask, nice=STUDY_NICE)
            self._backend_broken = False
        return self._backend

    def _window(self) -> int:
        return 2 * max(1, getattr(self._backend, "workers", 1))

    def _stop_cancelled(self) -> None:
        """End the admitted jobs whose cancel event is set (their chunks in flight are dropped)."""
        with self._lock:
            stopped = [a for a in self._active.values() if a.cancel.is_set()]
        for active in stopped:
            self._end(active.job_id, active, "cancelled")

    def _fill(self) -> None:
        """Submit chunks, one per admitted job in turn, until the backend's window is full."""
        while len(self._inflight) < self._window():
            with self._lock:
                ready = [a for a in self._active.values() if a.todo and not a.cancel.is_set()]
                if not ready:
                    return
                # round robin: the job served longest ago (a new job first)
                active = min(ready, key=lambda a: a.served)
                self._served += 1
                active.served = self._served
            chunk_id = active.todo.popleft()
            try:
                future = self._get_backend().submit_chunk(active.run.job.study, active.run.cases(chunk_id))
            except Exception as exc:  # noqa: BLE001 - a broken pool, a lost cluster
                self._backend_broken = True
                self._end(active.job_id, active, None, error=exc)
                continue
            active.inflight += 1
            self._inflight[future] = (active, chunk_id)

    def _collect(self, future: Future) -> None:
        """A chunk came back: write it (unless its run has ended meanwhile); end a finished job."""
        active, chunk_id = self._inflight.pop(future)
        job_id = active.job_id
        with self._lock:
            current = self._active.get(job_id) is active
        if not current:
            return  # its run was cancelled or failed while the chunk ran (the job may run again: not this run)
        active.inflight -= 1
        if active.cancel.is_set():  # cancelled or purged: nothing more is written
            self._end(job_id, active, "cancelled")
            return
        try:
            rows = future.result()
            active.run.record(chunk_id, rows)
        except Exception as exc:  # noqa: BLE001 - the runner failed (not a case: those are rows)
            self._backend_broken = not isinstance(exc, OSError)  # a write error does not break the backend
            self._end(job_id, active, None, error=exc)
            return
        self.events.append(("chunk", job_id, chunk_id))
        if not active.todo and not active.inflight:
            self._end(job_id, active, "done")

    def _end(self, job_id: str, active: "_Active | None", state: str | None, *, error: BaseException | None = None) -> None:
        """A job stops: ``state`` written (``done`` or ``cancelled``), or the ``error`` recorded
        as ``failed``; a purged job's directory deleted. Its chunks still in flight are dropped."""
        for future, (owner, _) in list(self._inflight.items()):
            if owner.job_id == job_id and future.cancel():
                del self._inflight[future]
        with self._lock:
            purged = job_id in self._purged
            again = job_id in self._resume_after and not purged and not self._closing
        try:
            if purged:
                pass
            elif error is not None:
                if active is not None:
                    active.run.fail(error)
                else:
                    self.job(job_id).mark("failed", error=f"{type(error).__name__}: {error}")
            elif state is not None and active is not None:
                active.run.finish(cancelled=state == "cancelled")
            elif state == "cancelled":
                self.job(job_id).mark("cancelled")
            if again:  # resumed while it was stopping: it is queued again, never shown as ended
                self.job(job_id).mark("queued")
        except (KeyError, OSError):
            pass  # purged meanwhile, or a full disk: the job is shown as it was last written
        with self._lock:
            if active is None or self._active.get(job_id) is active:
                self._active.pop(job_id, None)
            purged = job_id in self._purged  # a purge or a resume may have come while the state was written
            marked, again = again, job_id in self._resume_after and not purged and not self._closing
            self._resume_after.discard(job_id)
            self._purged.discard(job_id)
            if again:  # in the same step as the old run leaves: a purge sees the job queued or running, always
                self._cancel[job_id] = threading.Event()
                self._waiting.append(job_id)
            else:
                self._cancel.pop(job_id, None)
            self._last_job_end = time.monotonic()
        if again and not marked:  # before the scheduler's next step: no purge can have deleted it yet
            try:
                self.job(job_id).mark("queued")
            except (KeyError, OSError):
                pass
        if purged:  # purged while queued or running: delete what it wrote after the purge
            shutil.rmtree(self.path_of(job_id), ignore_errors=True)
        self.events.append(("finished", job_id, "purged" if purged else ("failed" if error is not None else state)))
        with self._lock:
            self._changed.notify_all()

    def _fail(self, job_id: str, exc: BaseException) -> None:
        self._backend_broken = True
        self._end(job_id, None, None, error=exc)

    def _release_if_broken(self) -> None:
        """A backend that failed a chunk (a broken pool, a lost cluster) is not reused: it is
        closed once its chunks in flight are back, and the next job starts a new one."""
        if self._backend_broken and not self._inflight and self._backend is not None:
            backend, self._backend = self._backend, None
            self._backend_broken = False
            try:
                backend.close()
            except Exception:  # noqa: BLE001 - already broken
                pass

    def _control(self, job_id: str) -> threading.Lock:
        """The lock that serialises the resume, cancel and purge of one job (issue 28, finding 4:
        a purge racing a resume answered 500s and left a directory re-created by the resume)."""
        with self._lock:
            return self._controls.setdefault(job_id, threading.Lock())

    def cancel(self, job_id: str) -> None:
        """Stop a queued or running job (its finished chunks are kept). KeyError: no such job."""
        with self._control(job_id):
            self._cancel_locked(job_id)

    def _cancel_locked(self, job_id: str, *, mark: bool = True) -> None:
        self.job(job_id)  # KeyError if it is gone (purged meanwhile)
        with self._lock:
            event = self._cancel.get(job_id)
            queued = job_id in self._waiting
            self._resume_after.discard(job_id)
        if event is not None:
            event.set()
            if queued and mark:  # (not for a purge: the scheduler may be deleting the directory)
                self.job(job_id).mark("cancelled")
            with self._lock:
                self._wake_locked()

    def resume(self, job_id: str) -> str:
        """Run an interrupted, cancelled or failed job on, keeping its finished chunks; answers
        what happened: ``queued``, ``after_cancel`` (it is still stopping: it runs on once its
        old run has stopped, whose late chunks are dropped), ``running`` (already queued or
        running: nothing to do), or ``done`` (nothing to resume). KeyError: no such job, or
        one being purged."""
        with self._control(job_id):
            job = self.job(job_id)
            with self._lock:
                if job_id in self._purged:
                    raise KeyError(job_id)
                event = self._cancel.get(job_id)
                if event is not None:
                    if not event.is_set():
                        return "running"
                    self._resume_after.add(job_id)
                    return "after_cancel"
            state = job.status().get("state")
            if state in ("interrupted", "cancelled", "failed"):
                self._queue(job_id)
                return "queued"
            return "done" if state == "done" else "running"

    def close(self, *, wait: bool = True) -> None:
        """Cancel every queued or running job of this application, stop its scheduler thread
        and its backend's workers (``wait=False``: in the background, once the chunks in
        flight are back)."""
        with self._lock:
            self._closing = True
            events = list(self._cancel.values())
            thread = self._thread
            self._wake_locked()
        for event in events:
            event.set()

        def stop() -> None:
            if thread is not None:
                thread.join()
            with self._lock:
                for job_id in list(self._waiting):
                    self._cancel.pop(job_id, None)
                self._waiting.clear()
            for active in list(self._active.values()):
                self._end(active.job_id, active, "cancelled")
            backend, self._backend = self._backend, None
            if backend is not None:
                backend.close()

        if wait:
            stop()
        else:
            threading.Thread(target=stop, name="idsice-study-close", daemon=True).start()

    def purge(self, job_id: str) -> None:
        """Cancel the job and delete its files. A run in progress is waited for (up to
        PURGE_WAIT_S) and, if still going then, deletes its files itself when it stops; no
        writer re-creates a deleted job directory (status and chunk writes never make their
        directory). KeyError: no such job (purged already)."""
        with self._control(job_id):
            self.job(job_id)
            with self._lock:
                if job_id in self._cancel:
                    self._purged.add(job_id)
                self._resume_after.discard(job_id)
            self._cancel_locked(job_id, mark=False)
            with self._lock:
                self._changed.wait_for(lambda: job_id not in self._cancel, timeout=PURGE_WAIT_S)
            shutil.rmtree(self.path_of(job_id), ignore_errors=True)
            with self._lock:
                self._known.pop(job_id, None)
                self._controls.pop(job_id, None)


@dataclass(eq=False)
class _Active:
    """An admitted job in the scheduler: its run, its cancel event, the chunks still to submit."""

    job_id: str
    run: JobRun
    cancel: threading.Event
    todo: deque
    inflight: int = 0
    served: int = 0  # the scheduler's clock when a chunk of this job was last submitted (0: never)
