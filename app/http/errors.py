"""What every HTTP route of the app shares: the error body and its OpenAPI entries.

Body of every 4xx: ``{"detail": [{"loc": [...], "path": "...", "msg": "...", "type": "...",
"limit": ...?}]}``; ``loc`` starts with where the value came from (``body``, ``query``,
``path``, ``header``, or ``scenario`` for a stored scenario). The REST API (:mod:`app.api`)
and the live routes (:mod:`app.live`) both use it.
"""

from __future__ import annotations

from fastapi import HTTPException
from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel

from idsice_core.mission.scenario import FILE_FIELDS


class ErrorItem(BaseModel):
    loc: list[str | int]
    path: str
    msg: str
    type: str
    limit: str | None = None


class ErrorOut(BaseModel):
    """Body of every 4xx: one item per error, ``loc`` naming the field."""

    detail: list[ErrorItem]


#: The 415 of a route with a JSON body: the body was sent with another Content-Type.
NOT_JSON = {415: 'the body is not sent as JSON; loc is ["header", "content-type"]'}


def error_responses(descriptions: dict[int, str]) -> dict[int, dict]:
    """OpenAPI ``responses`` entries for error statuses, each with the :class:`ErrorOut` body."""
    return {status: {"model": ErrorOut, "description": text} for status, text in descriptions.items()}


#: Most error items one answer lists; the rest are counted in a last item (type ``too_many_errors``).
MAX_ERRORS = 20


def cap_errors(items: list[dict], total: int | None = None, source: str = "body") -> list[dict]:
    """At most MAX_ERRORS of ``items``, then one item counting the others (``total`` errors in
    all, default ``len(items)``): a body of 90,000 unknown keys gets a 422 of a few kB, not 9.5 MB."""
    total = len(items) if total is None else total
    if total <= MAX_ERRORS:
        return items
    rest = total - MAX_ERRORS
    return [*items[:MAX_ERRORS], {"loc": [source], "path": "", "msg": f"{rest} more errors not listed (an answer lists at most "
                                  f"{MAX_ERRORS}; {total} in all)", "type": "too_many_errors"}]


def error_body(loc: list[str | int], msg: str, type_: str) -> dict:
    """The body of a 4xx answer with one item at ``loc`` (its first part says where: path, query, body, header)."""
    return {"detail": [{"loc": list(loc), "path": ".".join(str(p) for p in loc[1:]), "msg": msg, "type": type_}]}


def field_error(status_code: int, loc: list[str | int], msg: str, type_: str = "not_found") -> HTTPException:
    """An HTTPException whose body names the field at fault, e.g. ``(404, ["path", "scenario_id"], ...)``."""
    return HTTPException(status_code, detail=error_body(loc, msg, type_)["detail"])


def unreadable_json_message(cause: BaseException) -> str | None:
    """Why ``json.loads`` failed on a body other than by a syntax error, or None: bytes that
    are not UTF-8/16/32, nesting deeper than the parser's recursion limit, or an integer of
    more digits than Python converts (4300)."""
    if isinstance(cause, UnicodeDecodeError):
        return f"JSON decode error: the body is not UTF-8 text ({cause.reason} at byte {cause.start})"
    if isinstance(cause, RecursionError):
        return "JSON decode error: the body is nested too deeply (arrays or objects inside each other)"
    if isinstance(cause, ValueError) and "integer string conversion" in str(cause):
        return f"JSON decode error: a number in the body has too many digits ({cause})"
    return None


def json_invalid_response(msg: str) -> JSONResponse:
    """The 422 ``json_invalid`` at ``["body"]`` of a body that is not readable JSON."""
    from fastapi.responses import JSONResponse

    return JSONResponse(error_body(["body"], msg, "json_invalid"), status_code=422)


#: Scenario fields that name a file on the server: a request may not set them (a study may
#: not sweep or link them at all: the Study model refuses it).
SERVER_FILE_FIELDS = FILE_FIELDS


def refuse_server_files(scenario, loc: tuple = ("body",)) -> None:
    """Raise a 422 if a scenario in a request names a file on the server.

    A request must not make the server read a path of its choosing (``/etc/...``, a FIFO, a
    huge file): over HTTP the orbit parts use the space-weather file bundled with IDSICE, and
    another file is for the CLI (``idsice run``).
    """
    if scenario.environment.space_weather_file is not None:
        raise RequestValidationError([{
            "type": "server_file", "loc": (*loc, "environment", "space_weather_file"),
            "msg": "a request cannot name a file on the server: over the API, space_weather \"celestrak\" uses the file "
                   "bundled with IDSICE; use the CLI (idsice run) with another file",
            "input": scenario.environment.space_weather_file}])


# --- work that outlives its client -------------------------------------------------------------
class ClientGone(Exception):
    """The client closed its connection before its answer was ready; its work was cancelled."""


async def _disconnected(request) -> None:
    """Return once the client of ``request`` has gone (its body has been read already)."""
    while True:
        message = await request.receive()
        if message["type"] == "http.disconnect":
            return


async def wait_or_cancel(request, futures, *, cancel: bool = True) -> None:
    """Wait until every ``concurrent.futures.Future`` of ``futures`` is done; if the client of
    ``request`` disconnects first, cancel them (unless ``cancel`` is False: the caller
    decides) and raise :class:`ClientGone`. Their results are read from the futures."""
    import asyncio

    if not futures:
        return
    waiting = asyncio.gather(*(asyncio.wrap_future(f) for f in futures), return_exceptions=True)
    # A cancelled gather ends with a CancelledError as its exception: read it, or asyncio logs
    # "_GatheringFuture exception was never retrieved" once the future is collected.
    waiting.add_done_callback(lambda f: f.cancelled() or f.exception())
    watcher = asyncio.ensure_future(_disconnected(request))
    try:
        done, _ = await asyncio.wait({waiting, watcher}, return_when=asyncio.FIRST_COMPLETED)
    except asyncio.CancelledError:
        watcher.cancel()
        waiting.cancel()
        if cancel:
            for future in futures:
                future.cancel()
        raise
    if waiting in done:
        watcher.cancel()
        return
    if cancel:
        for future in futures:
            future.cancel()
    waiting.cancel()
    raise ClientGone()


#: Header in which the dashboard names its live session on its REST requests (fairness on a
#: server without keys).
SESSION_HEADER = "x-idsice-session"


def client_key(request) -> str:
    """The fairness key of a REST request: its access key's owner on a team server; else the
    live session the page names in ``X-Idsice-Session`` (one that exists); else one key for
    all anonymous clients. Never the connection: a client that opened 42 connections got 42
    shares (issue 28)."""
    return fairness_key(request.scope, getattr(request.app.state, "live", None))


_LIVE_SESSIONS = "/live/sessions/"


def fairness_key(scope, live) -> str:
    """The fairness key of an HTTP request's ASGI ``scope`` (:func:`client_key`), a live route's
    being the session its path names; ``live``: the application's live sessions (None: none).
    A session that does not exist is no key of its own: made-up ids share the anonymous one."""
    owner = scope.get("state", {}).get("owner")
    if owner is not None:
        return f"key:{owner.id}"
    if live is None:
        return "anonymous"
    path = scope.get("path", "")
    session = path[len(_LIVE_SESSIONS):].split("/", 1)[0] if path.startswith(_LIVE_SESSIONS) else None
    if not session:
        wanted = SESSION_HEADER.encode()
        session = next((v.decode("latin-1") for k, v in scope.get("headers", ()) if k == wanted), None)
    if session and live.get(session, None) is not None:
        return f"session:{session}"
    return "anonymous"
