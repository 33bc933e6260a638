"""Error answers of the API: every input or numerical problem is a 422 naming the field.

Body of a 422: ``{"detail": [{"loc": [...], "path": "attitude.duration_s", "msg": "...",
"type": "...", "limit": "attitude_duration_s_max"?}]}``. ``loc`` starts with where the value
came from (``body``, ``query``, ``path``, or ``scenario`` for a stored scenario); ``path`` is
the dotted scenario field. An :class:`~idsice_core.errors.IdsiceError` from the core (a
numerical failure included) becomes a 422 with its message as the reason, never a 500.

Every other 4xx has the same body: a missing scenario or job is a 404 at ``["path",
"scenario_id"]``, an unknown route a 404 at ``["url"]``, a wrong method a 405 at
``["method"]``, a body sent as something other than JSON a 415 at ``["header",
"content-type"]``; the request guard (:mod:`app.http.guard`) answers 400 / 403 / 413 at
``["header", "host"]``, ``["header", "origin"]`` and ``["body"]``.
"""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from pydantic import ValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.requests import ClientDisconnect

from app.http.errors import (  # noqa: F401 - re-exported for the API's routes
    MAX_ERRORS,
    ClientGone,
    cap_errors,
    error_body,
    field_error,
    json_invalid_response,
    unreadable_json_message,
)
from app.storage.atomic import DISK_FULL_ERRNOS, StorageLimit
from app.compute.workers import BudgetExceeded, WorkerLost
from idsice_core.errors import IdsiceError
from idsice_core.mission.scenario import describe_errors

UNPROCESSABLE = 422


def _loc_parts(path: str) -> list[str | int]:
    return [int(p) if p.isdigit() else p for p in path.split(".") if p]


def idsice_error_items(exc: IdsiceError, source: str) -> list[dict]:
    """The 422 items of a core error; ``source`` is the loc's first part."""
    path = exc.parameter or ""
    return [{"loc": [source, *_loc_parts(path)], "path": path, "msg": str(exc), "type": type(exc).__name__}]


def _source(request: Request) -> str:
    """Where the scenario of this request came from: its body, or the store."""
    return "body" if request.method in ("POST", "PUT", "PATCH") else "scenario"


UNSUPPORTED_MEDIA_TYPE = 415


def _is_json_media_type(content_type: str) -> bool:
    """FastAPI's rule: ``application/json`` or ``application/*+json`` bodies are parsed as JSON."""
    media = content_type.split(";", 1)[0].strip().lower()
    return media == "application/json" or (media.startswith("application/") and media.endswith("+json"))


async def _request_validation(request: Request, exc: RequestValidationError) -> JSONResponse:
    errors = exc.errors()
    content_type = request.headers.get("content-type")
    if content_type and not _is_json_media_type(content_type) and any(
            tuple(e["loc"]) == ("body",) and isinstance(e.get("input"), (bytes, bytearray)) for e in errors):
        # The body was not parsed at all: the fault is the Content-Type, not a field of the body.
        msg = f"the body must be sent as JSON (Content-Type: application/json), not as {content_type!r}"
        return JSONResponse(error_body(["header", "content-type"], msg, "unsupported_media_type"), status_code=UNSUPPORTED_MEDIA_TYPE)
    # Only the first MAX_ERRORS are described: the others are counted, not rendered.
    total = getattr(exc, "total", len(errors))  # a body validated in a worker sends only the first errors
    items = cap_errors(describe_errors(errors[:MAX_ERRORS], strip=1), total)
    return JSONResponse({"detail": items}, status_code=UNPROCESSABLE)


def _unreadable_body(exc: StarletteHTTPException) -> JSONResponse | None:
    """FastAPI's 400 for a body that ``json.loads`` cannot decode (not text, nested 1000 deep,
    an integer of 4300 digits or more), as the 422 ``json_invalid`` at ``["body"]`` that other
    bad JSON gets."""
    msg = unreadable_json_message(exc.__cause__) if exc.status_code == 400 and exc.__cause__ is not None else None
    return None if msg is None else json_invalid_response(msg)


async def _validation(request: Request, exc: ValidationError) -> JSONResponse:
    # A scenario validated inside a handler (e.g. a stored file): not a request field.
    return JSONResponse({"detail": describe_errors(exc, prefix=("scenario",))}, status_code=UNPROCESSABLE)


async def _idsice(request: Request, exc: IdsiceError) -> JSONResponse:
    return JSONResponse({"detail": idsice_error_items(exc, _source(request))}, status_code=UNPROCESSABLE)


async def _budget(request: Request, exc: BudgetExceeded) -> JSONResponse:
    """A part past its CPU-time budget: a 422 at the field that drives its cost, naming the budget."""
    path = exc.parameter or ""
    item = {"loc": [_source(request), *_loc_parts(path)], "path": path, "msg": str(exc), "type": "budget_exceeded",
            "limit": exc.setting}
    return JSONResponse({"detail": [item]}, status_code=UNPROCESSABLE)


async def _worker_lost(request: Request, exc: WorkerLost) -> JSONResponse:
    return JSONResponse(error_body(["request"], f"{exc}; try again", "worker_lost"), status_code=503)


INSUFFICIENT_STORAGE = 507


async def _storage_limit(request: Request, exc: StorageLimit) -> JSONResponse:
    """A write that would pass a storage limit of the settings: 507 naming the limit."""
    body = error_body(["storage", exc.where], str(exc), "storage_limit")
    body["detail"][0]["limit"] = exc.setting
    return JSONResponse(body, status_code=INSUFFICIENT_STORAGE)


async def _os_error(request: Request, exc: OSError) -> JSONResponse:
    """A write that failed: a full disk (or quota) is a 507 saying so; nothing half-made is
    left (the writes are atomic, a new job's directory is removed)."""
    if exc.errno in DISK_FULL_ERRNOS:
        msg = f"the server's disk is full ({exc.strerror or exc}); nothing was stored: free some space or purge study jobs"
        return JSONResponse(error_body(["storage", "disk"], msg, "disk_full"), status_code=INSUFFICIENT_STORAGE)
    return JSONResponse(error_body(["storage", "disk"], f"the server could not read or write its files ({exc.strerror or exc})",
                                   "storage_error"), status_code=500)


async def _client_gone(request: Request, exc: ClientGone | ClientDisconnect) -> Response:
    return Response(status_code=499)  # nobody reads it: the client has gone


_ROUTE_LOC = {404: ["url"], 405: ["method"]}


async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
    """Any other HTTP error (unknown route, wrong method, missing resource) in the same shape."""
    unreadable = _unreadable_body(exc)
    if unreadable is not None:
        return unreadable
    if isinstance(exc.detail, list):
        body = {"detail": exc.detail}
    else:
        loc = _ROUTE_LOC.get(exc.status_code, ["request"])
        msg = f"{exc.detail}: {request.method} {request.url.path}" if exc.status_code in _ROUTE_LOC else str(exc.detail)
        body = error_body(loc, msg, f"http_{exc.status_code}")
    return JSONResponse(body, status_code=exc.status_code, headers=getattr(exc, "headers", None))


def install_error_handlers(app: FastAPI) -> None:
    """Map request validation errors, scenario validation errors and IdsiceError to 422, and
    every other HTTP error to the same body shape."""
    app.add_exception_handler(StarletteHTTPException, _http)
    app.add_exception_handler(RequestValidationError, _request_validation)
    app.add_exception_handler(ValidationError, _validation)
    app.add_exception_handler(IdsiceError, _idsice)
    app.add_exception_handler(BudgetExceeded, _budget)
    app.add_exception_handler(WorkerLost, _worker_lost)
    app.add_exception_handler(ClientGone, _client_gone)
    # a client gone while its request waited its turn (app.http.fairness): nobody to answer, nothing to log
    app.add_exception_handler(ClientDisconnect, _client_gone)
    app.add_exception_handler(StorageLimit, _storage_limit)
    app.add_exception_handler(OSError, _os_error)
