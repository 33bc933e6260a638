"""Batch studies as background jobs: ``/api/v1/studies``.

- ``POST /studies``: validate a study (``idsice-study/1``), queue it, answer 202 with its id.
- ``GET /studies``: every job, newest first.
- ``GET /studies/catalogue``: the outputs a study may ask for, the limits, the JSON Schema.
- ``GET /studies/{id}``: state and progress (cases done, failed, cases/s).
- ``GET /studies/{id}/study``: its study file (settings and base scenario).
- ``GET /studies/{id}/results?format=json|csv``: the finished rows (in case order; partial
  while the job runs), ``offset``/``limit`` to page.
- ``DELETE /studies/{id}``: cancel (``purge=true`` also deletes its files).
- ``POST /studies/{id}/resume``: run an interrupted or cancelled job on, keeping finished cases.

The jobs themselves (queueing, the runner thread, the shared backend, purging) are
:class:`app.batch.jobs.StudyJobs`; this module only routes.
"""

from __future__ import annotations

import json
from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Query, Request, Response, status
from fastapi import Path as PathParam
from fastapi.responses import StreamingResponse

from app.batch import StudyJob
from app.batch.result_files import csv_text
from app.http.auth import owner_id
from app.http.errors import refuse_server_files
from app.http.threads import iterate_in
from app.batch.jobs import JOB_ID_PATTERN, StudyJobs
from idsice_core.mission.catalogue import DISPLAY_UNITS
from idsice_core.mission.study import CATALOGUE, STUDY_LIMITS, Study, study_json_schema

from app.http.bodies import BoundedBodyRoute
from .deps import app_member
from .download_cache import DownloadCache
from .errors import field_error
from .models import (
    NOT_JSON,
    StudyCatalogueOut,
    StudyJobOut,
    StudyListItemOut,
    StudyResultsOut,
    error_responses,
)

router = APIRouter(prefix="/studies", tags=["studies"], route_class=BoundedBodyRoute)

JobId = Annotated[str, PathParam(pattern=JOB_ID_PATTERN.pattern, description="job id (32 hexadecimal characters)")]
_ERRORS = error_responses({422: "invalid study or limit exceeded; loc names the field", **NOT_JSON})
_NO_JOB = error_responses({404: "no study job with that id"})


def get_jobs(request: Request) -> StudyJobs:
    """The application's :class:`StudyJobs`, created on first use."""
    return app_member(request, "study_jobs", StudyJobs.from_settings)


JobsDep = Annotated[StudyJobs, Depends(get_jobs)]


def _no_job(job_id: str):
    return field_error(status.HTTP_404_NOT_FOUND, ["path", "job_id"], f"no study job with id {job_id}")


def _job_or_404(jobs: StudyJobs, job_id: str, request: Request) -> StudyJob:
    """The job, if it exists and belongs to the request's access key (another key's: 404, as
    if it did not exist)."""
    try:
        job = jobs.job(job_id)
    except KeyError:
        raise _no_job(job_id) from None
    owner = owner_id(request)
    if owner is not None and job.owner != owner:
        raise _no_job(job_id)
    return job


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
@router.post("", status_code=status.HTTP_202_ACCEPTED, response_model=StudyJobOut, responses=_ERRORS)
def start_study(study: Study, jobs: JobsDep, request: Request) -> dict:
    """Validate the study and queue it; the job runs in the background. Answer: its id and status."""
    refuse_server_files(study.base, ("body", "base"))  # (its axes cannot name one: the Study model refuses it)
    job_id = jobs.start(study, owner_id(request))
    return _describe(job_id, jobs.job(job_id))


@router.get("", response_model=list[StudyListItemOut])
def list_studies(jobs: JobsDep, request: Request) -> list[dict]:
    """Every study job (of the request's access key, on a team server), newest first (id, name, state, progress)."""
    out = []
    for job_id in jobs.owned(owner_id(request)):
        try:
            d = _describe(job_id, jobs.job(job_id))
        except (KeyError, OSError, ValueError):
            continue
        out.append({k: d[k] for k in ("id", "name", "state", "n_cases", "n_done", "n_failed", "progress", "created_unix")})
    return sorted(out, key=lambda d: d.get("created_unix") or 0.0, reverse=True)


@router.get("/catalogue", response_model=StudyCatalogueOut)
def catalogue() -> dict:
    """What a study may contain: the outputs (walked from the result classes, with units,
    types and cost), the size limits and the JSON Schema."""
    return {"outputs": CATALOGUE, "limits": dict(STUDY_LIMITS), "display_units": DISPLAY_UNITS, "schema": study_json_schema()}


@router.get("/{job_id}", response_model=StudyJobOut, responses=_NO_JOB)
def study_status(job_id: JobId, jobs: JobsDep, request: Request) -> dict:
    """State (queued, running, done, cancelled, failed, interrupted) and progress of a job."""
    return _describe(job_id, _job_or_404(jobs, job_id, request))


@router.get("/{job_id}/study", response_model=Study, responses=_NO_JOB)
def study_file(job_id: JobId, jobs: JobsDep, request: Request) -> Study:
    """The job's study file (``idsice-study/1``, canonical form, its base scenario whole): what
    the study page shows as a loaded job's settings, and a file ``idsice sweep`` runs again."""
    return _job_or_404(jobs, job_id, request).study  # the validated model as it is (a stored study is not validated again)


#: Rows of one JSON or NDJSON answer unless ``limit`` says otherwise (CSV streams every row).
JSON_ROWS_DEFAULT = 10_000


@router.get("/{job_id}/results", response_model=StudyResultsOut,
            responses={**_NO_JOB, 200: {"content": {"text/csv": {"schema": {"type": "string"}},
                                                    "application/x-ndjson": {"schema": {"type": "string"}}}}})
def study_results(
    job_id: JobId,
    jobs: JobsDep,
    request: Request,
    format: Annotated[Literal["json", "ndjson", "csv"], Query(
        description="json (columns + rows), ndjson (a header line, then one JSON array per row) or csv")] = "json",
    offset: Annotated[int, Query(ge=0, le=STUDY_LIMITS["cases_max"], description="first row (of the finished rows)")] = 0,
    limit: Annotated[int | None, Query(ge=1, le=STUDY_LIMITS["cases_max"],
                                       description=f"largest number of rows (JSON and NDJSON default {JSON_ROWS_DEFAULT}; CSV default all)")] = None,
):
    """The finished rows in case order (all of them once the job is done), paged by offset and limit.

    Every format is streamed chunk by chunk from the job's files (a chunk's rows at a time in
    memory, encoded in a thread of the ``downloads`` pool, :mod:`app.http.threads`): a
    100,000-case study is never built whole, and 100 downloads at once hold 4 threads, not the
    server's shared pool. A done job's answer is encoded once, then sent from memory
    (:mod:`app.api.download_cache`).
    """
    job = _job_or_404(jobs, job_id, request)
    state = job.status().get("state")
    columns = job.study.columns()
    cache = app_member(request, "download_cache", lambda settings: DownloadCache())
    key = (job_id, format, offset, limit)

    def answer(pieces, media_type: str, headers: dict):
        """The encoded rows: from memory if a done job's were encoded before, else streamed (and kept, if done)."""
        headers = {**headers, "X-Study-State": str(state)}
        if state != "done":
            return StreamingResponse(iterate_in(request.app, "downloads", pieces), media_type=media_type, headers=headers)
        kept = cache.get(key)
        if kept is not None:
            return Response(kept, media_type=media_type, headers=headers)
        return StreamingResponse(iterate_in(request.app, "downloads", cache.kept(pieces, key)), media_type=media_type,
                                 headers=headers)

    if format == "csv":
        def text():
            yield csv_text(columns, [])
            for rows in job.row_batches(offset, limit):
                yield csv_text(columns, rows).split("\n", 1)[1]

        return answer(text(), "text/csv", {"Content-Disposition": f'attachment; filename="study-{job_id[:12]}.csv"'})
    limit = JSON_ROWS_DEFAULT if limit is None else limit
    finished = sum(len(job.chunk_indices(k)) for k in job.finished_chunks())  # rows written so far

    def next_offset(sent: int):
        return offset + sent if offset + sent < finished and sent >= limit else None

    def cells(row: dict) -> str:
        return json.dumps([row.get(c) for c in columns], separators=(",", ":"))

    if format == "ndjson":
        def lines():
            yield json.dumps({"id": job_id, "state": state, "n_cases": job.n_cases, "offset": offset, "columns": columns}) + "\n"
            for rows in job.row_batches(offset, limit):
                yield "".join(cells(r) + "\n" for r in rows)

        return answer(lines(), "application/x-ndjson", {})

    def document():
        yield json.dumps({"id": job_id, "state": state, "n_cases": job.n_cases, "offset": offset, "columns": columns})[:-1]
        yield ',"rows":['
        sent = 0
        for rows in job.row_batches(offset, limit):
            if rows:
                yield ("," if sent else "") + ",".join(cells(r) for r in rows)
                sent += len(rows)
        yield f'],"next_offset":{json.dumps(next_offset(sent))}}}'

    # The shape is StudyResultsOut (documented above), written as it streams.
    return answer(document(), "application/json", {})


@router.delete("/{job_id}", response_model=StudyJobOut,
               responses={**_NO_JOB, 204: {"description": "purged: the job and its files are deleted"}})
def cancel_study(
    job_id: JobId, jobs: JobsDep, request: Request,
    purge: Annotated[bool, Query(description="also delete the job's files")] = False,
):
    """Cancel a queued or running job (finished cases are kept unless ``purge``)."""
    job = _job_or_404(jobs, job_id, request)
    try:
        if purge:
            jobs.purge(job_id)
            cache = getattr(request.app.state, "download_cache", None)
            if cache is not None:
                cache.forget(job_id)
            return Response(status_code=status.HTTP_204_NO_CONTENT)
        jobs.cancel(job_id)
    except KeyError:  # purged by another request meanwhile
        raise _no_job(job_id) from None
    return _describe(job_id, job)


@router.post("/{job_id}/resume", status_code=status.HTTP_202_ACCEPTED, response_model=StudyJobOut,
             responses={**_NO_JOB, **error_responses({409: "the job is done: every case has its row"})})
def resume_study(job_id: JobId, jobs: JobsDep, request: Request) -> dict:
    """Queue an interrupted, cancelled or failed job again; finished cases are not redone. A job
    still stopping (cancelled a moment ago) runs on once its old run has stopped; a queued or
    running job is left as it is."""
    job = _job_or_404(jobs, job_id, request)
    try:
        outcome = jobs.resume(job_id)
    except KeyError:  # purged meanwhile (issue 28, finding 4: was a 500)
        raise _no_job(job_id) from None
    if outcome == "done":
        raise field_error(status.HTTP_409_CONFLICT, ["path", "job_id"], f"study job {job_id} is done: nothing to resume",
                          "job_done")
    described = _describe(job_id, job)
    if outcome == "after_cancel":
        described["state"] = "queued"
    return described
