"""The live dashboard routes (prefix ``/live``): they order, cache and schedule; they compute nothing.

Every number comes from one part function of the mission layer
(:func:`idsice_core.mission.evaluate.evaluate_part`), the same road as the REST API; results
are cached by the part's declared inputs (:mod:`app.live.sessions`), and the slow parts run
in the refine workers (:mod:`app.compute.workers`).

``POST /live/sessions``
    A new session: ``{session_id, viewer_port, viewer_path}``. The page opens the viewer
    iframe on ``viewer_path`` so that its viser client joins this session only.
``POST /live/sessions/{id}/update``
    The fast path of a control change: ``{seq, scenario, view}`` in, the cheap parts out
    (``sizing``, ``linear_attitude``, ``cd_profile``), and the session's 3D view redrawn. An
    LQR weight recomputes only the linear response; the frame gas (or leak rate) only the
    frame check.
``POST /live/sessions/{id}/refine``
    The slow parts for the same state: ``attitude`` (Figs. 9-11, AC playback), ``deorbit``
    with its spread (Fig. 12), ``track`` (the Earth view), ``lifetime``,
    ``authority_curve`` (Fig. 14) and ``frame_window_curve`` (the frame's gas window
    against sail scale).
``POST /live/sessions/{id}/frame``
    Playback: redraw the 3D view at playback time ``t_s`` (no computation).
``GET /live/sessions/{id}``
    The session's viewers (count, and the caption each one shows).

Stale results: every request carries the page's sequence number ``seq`` (one per state
change; a refine carries the seq of the scenario change it belongs to). A session remembers
the newest seq it has seen and the seq of its newest scenario; an update older than the
newest seq, or a refine older than the newest scenario, answers ``{"stale": true}`` without
touching the view, and a refine that is overtaken stops between its parts. The page also
drops any answer older than the one it shows.

At most one update computes per session at a time; one that a newer seq overtakes while it
waits for its turn is answered stale without computing (issue 28, finding 2: 100 connections
looping one session's update computed 379 answers that were all stale, and grew the server by
500 MB). Its body is validated first all the same: an invalid update is a 422 naming the field,
stale or not (validating the overtaken updates of a flood cost ~0.2 ms each; the key's fairness,
:mod:`app.http.fairness`, bounds how many come). The update's parts run in the update worker
processes (:class:`app.compute.pools.RefineWorker`), its view in the application's ``live``
thread pool (:mod:`app.http.threads`), never in the pool that serves the other routes.
"""

from __future__ import annotations

import json
import time

import numpy as np
import orjson
from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse
from app.http.bodies import BoundedBodyRoute
from app.http.auth import owner_id
from app.http.errors import NOT_JSON, error_responses, field_error, refuse_server_files
from app.compute.workers import WorkerLost
from app.http.threads import run_in
from app.scene.playback import (
    MODES,
    VIEWS,
    AttitudePlayback,
    DeorbitPlayback,
    playback_duration_s,
)
from idsice_core.errors import IdsiceError
from idsice_core.mission.evaluate import PART_SPECS, part_batches

from .models import (
    REFINE_PARTS,
    UPDATE_PARTS,
    FrameIn,
    FrameOut,
    RefineIn,
    RefineOut,
    SessionOut,
    SessionStatusOut,
    UpdateIn,
    UpdateOut,
    page_parts,
)
from .sessions import GEOMETRY_INPUTS, LiveSession, LiveSessions, SharedTask, inputs_key, part_key

router = APIRouter(prefix="/live", tags=["live dashboard"], route_class=BoundedBodyRoute)

_SESSION_ERRORS = error_responses({404: "no live session with that id (create one with POST /live/sessions)"})
_BODY_ERRORS = {**_SESSION_ERRORS, **error_responses({422: "invalid request; loc names the field", **NOT_JSON})}


class FastJSONResponse(JSONResponse):
    """JSON straight from plain dicts and lists, encoded by orjson.

    Returning a Response skips FastAPI's validation and ``jsonable_encoder`` walk of the
    answer, which cost several ms on the ~300-point series of a live update; the response
    models document the shape (and the tests check the answers against them). orjson writes
    the same floats as ``json`` (shortest round-trip) in a thirteenth of the time (a live update
    of 49 kB: 0.15 ms against 2.0 ms, all of it holding the interpreter lock: a third of the
    server's share of the lock under the 8-user load, bench/README.md). Its one refusal, an
    integer beyond 64 bits, goes to ``json`` (a page's ``seq`` is at most SEQ_MAX). The results hold
    no NaN: :func:`idsice_core.mission.evaluate_builders.build` refuses them.
    """

    def render(self, content) -> bytes:
        try:
            return orjson.dumps(content)
        except TypeError:
            return json.dumps(content, separators=(",", ":"), allow_nan=False).encode("utf-8")


def _live(request: Request) -> LiveSessions:
    return request.app.state.live


def _session(request: Request, session_id: str) -> LiveSession:
    session = _live(request).get(session_id, owner_id(request))
    if session is None:
        raise field_error(404, ["path", "session_id"], f"unknown live session {session_id!r}: create one with POST /live/sessions")
    return session


def _ms(start: float) -> float:
    return round((time.perf_counter() - start) * 1e3, 3)


def _playback(session: LiveSession) -> dict:
    return {"duration_s": playback_duration_s(session.view.mode, session.view.view, session.attitude, session.deorbit)}


def _failure(part: str, exc: Exception) -> str:
    """Why a part has no result: the core's message (naming the field), or a missing core model."""
    if isinstance(exc, ImportError):
        return f"{part}: the core model is not installed ({exc})"
    if not isinstance(exc, IdsiceError):
        return f"{part}: internal error {type(exc).__name__}: {exc}"
    return f"{exc.parameter or part}: {exc}"


@router.get("/sessions/{session_id}", response_model=SessionStatusOut, responses=_SESSION_ERRORS)
async def session_status(session_id: str, request: Request) -> dict:
    """What the session's viewers show: how many are connected and each one's caption."""
    live = _live(request)
    session = _session(request, session_id)
    scenes = live.hub.scenes(session_id) if live.hub is not None else []
    captions = [scene.last_frame.caption for scene in scenes if scene.last_frame is not None]
    with session.lock:
        return {"session_id": session_id, "latest_seq": session.latest_seq, "viewers": len(scenes), "viewer_captions": captions,
                "mode": session.view.mode, "view": session.view.view}


@router.post("/sessions", response_model=SessionOut)
async def create_session(request: Request) -> dict:
    """Start a live session for one browser tab."""
    live = _live(request)
    session = live.create(owner_id(request))
    port = live.hub.port if live.hub is not None else None
    return {"session_id": session.session_id, "viewer_port": port, "viewer_path": f"/session/{session.session_id}",
            "modes": list(MODES), "views": list(VIEWS), "parts": page_parts()}


@router.post("/sessions/{session_id}/update", response_model=UpdateOut, response_class=FastJSONResponse, responses=_BODY_ERRORS)
async def update(session_id: str, body: UpdateIn, request: Request):
    """Fast results for a control change, and the 3D view redrawn (see the module docstring)."""
    start = time.perf_counter()
    live = _live(request)
    session = _session(request, session_id)
    refuse_server_files(body.scenario, ("body", "scenario"))
    if not session.admit(body.seq):
        return FastJSONResponse({"seq": body.seq, "stale": True})
    async with session.update_turn:  # one update of a session computes at a time
        if body.seq != session.latest_seq:  # overtaken while it waited: dropped before it computes
            return FastJSONResponse({"seq": body.seq, "stale": True})
        return await run_in(request.app, "live", _updated, live, session, body, start)


def _updated(live: LiveSessions, session: LiveSession, body: UpdateIn, start: float):
    """The update's parts, the session's state and its 3D view (in a thread of the live pool)."""
    scenario = body.scenario
    timings: dict[str, float] = {}
    results: dict = {}
    errors: dict[str, str] = {}
    fairness = session.owner or session.session_id  # by tab, or by access key on a team server
    for part in UPDATE_PARTS:
        t0 = time.perf_counter()
        try:
            # in an update worker: the part's numerics never hold the server's interpreter lock
            results[part], reused = live.results.get(part, part_key(part, scenario),
                                                     lambda p=part: live.worker.run_update(fairness, p, scenario))
        except (IdsiceError, ImportError, WorkerLost) as exc:
            errors[part] = _failure(part, exc)
            reused = False
        timings[part] = 0.0 if reused else _ms(t0)
    for part in [p for p in results if PART_SPECS[p].refresh is not None]:
        try:
            results[part] = PART_SPECS[part].refresh(results[part], scenario)
        except IdsiceError as exc:
            errors[part] = _failure(part, exc)
            del results[part]
    with session.lock:
        if body.seq != session.latest_seq:
            return FastJSONResponse({"seq": body.seq, "stale": True})
        geometry_changed = session.scenario is None or inputs_key(session.scenario, *GEOMETRY_INPUTS) != inputs_key(scenario, *GEOMETRY_INPUTS)
        if session.scenario is None or session.scenario != scenario:
            session.scenario_seq = body.seq
        session.scenario, session.view = scenario, body.view
        session.frame_ok = results["sizing"].frame.ok if "sizing" in results else None
        if geometry_changed:
            session.attitude = None  # a recorded run of another design must not be played back on this one
        t0 = time.perf_counter()
        live.draw(session)
        timings["view"] = _ms(t0)
    out: dict = {"seq": body.seq, "stale": False, **{part: result.to_json_dict() for part, result in results.items()}}
    out["errors"] = errors
    out["playback"] = _playback(session)
    out["scenario"] = scenario.to_json_dict()
    out["server_ms"] = _ms(start)
    out["timings_ms"] = timings
    return FastJSONResponse(out)


@router.post("/sessions/{session_id}/refine", response_model=RefineOut, response_class=FastJSONResponse, responses=_BODY_ERRORS)
async def refine(session_id: str, body: RefineIn, request: Request):
    """Slow results for the state ``seq``: every part at once, in parallel in the refine workers.

    The parts run in the refine workers (:class:`app.compute.pools.RefineWorker`), round robin
    across tabs, a tab's parts on every worker at once, within the CPU-time budget (a part past
    it is an error naming the field that drives its cost). The parts of a group share one task
    and its work (the de-orbit, its track and the lifetime: one batch of propagations,
    :func:`idsice_core.mission.evaluate.part_batches`), each result the same as its part's own. A
    part whose tab has closed the request is cancelled, unless another request waits for the
    same result. The answer is ``stale`` if a newer scenario arrived meanwhile.
    """
    start = time.perf_counter()
    live = _live(request)
    session = _session(request, session_id)
    refuse_server_files(body.scenario, ("body", "scenario"))
    if not session.refine_current(body.seq):
        return FastJSONResponse({"seq": body.seq, "stale": True})
    scenario = body.scenario
    fairness = session.owner or session_id  # by tab, or by access key on a team server (a key's tabs share its turns)
    wanted = [part for part in REFINE_PARTS if part in body.parts]
    keys = {part: part_key(part, scenario) for part in wanted}
    shared = {}
    for batch in part_batches([part for part in wanted if not live.results.known(part, keys[part])]):
        if len(batch) > 1:
            group = SharedTask(lambda parts=batch: live.worker.submit_batch(fairness, parts, scenario), batch)
            shared.update({part: group for part in batch})

    def submit(part):
        return shared[part].submit(part) if part in shared else live.worker.submit(fairness, part, scenario)

    got = await live.results.get_many_async(keys, submit, request)  # ClientGone propagates: the client has gone
    elapsed = _ms(start)
    results: dict = {}
    errors: dict[str, str] = {}
    timings = {part: 0.0 if reused else elapsed for part, (_, reused) in got.items()}
    for part in wanted:
        value, _ = got[part]
        if isinstance(value, BaseException):
            errors[part] = _failure(part, value)  # one part failing must not hide the others; the page shows why
        else:
            results[part] = value
    # The session's lock may be held by an /update drawing its view: not in the event loop.
    return await run_in(request.app, "live", _refined, live, session, body, results, errors, timings, start)


def _refined(live: LiveSessions, session: LiveSession, body: RefineIn, results: dict, errors: dict, timings: dict, start: float):
    scenario = body.scenario
    with session.lock:
        if body.seq < session.scenario_seq:
            return FastJSONResponse({"seq": body.seq, "stale": True})  # the view shows a newer scenario: keep its runs
        if session.scenario != scenario:
            # The newest scenario, whose /update has not landed yet: a refine of cached parts can answer
            # first. It was answered stale, and the page, which sends one refine a scenario, waited for good.
            if session.scenario is None or inputs_key(session.scenario, *GEOMETRY_INPUTS) != inputs_key(scenario, *GEOMETRY_INPUTS):
                session.attitude = None  # a recorded run of another design must not be played back on this one
            session.scenario, session.scenario_seq = scenario, body.seq
        if "attitude" in results:
            series = results["attitude"].series
            session.attitude = AttitudePlayback(np.asarray(series.t_s, float), np.radians(series.euler_deg), np.radians(series.deltas_deg))
        if "track" in results:
            session.deorbit = DeorbitPlayback(np.asarray(results["track"].t_s), np.asarray(results["track"].position_m))
        live.draw(session)
    for part in [p for p in results if not PART_SPECS[p].to_page]:
        del results[part]  # drawn in the 3D view (the track): the page does not need the positions
    out: dict = {"seq": body.seq, "stale": False, **{part: result.to_json_dict() for part, result in results.items()}}
    out["errors"] = errors
    out["playback"] = _playback(session)
    out["server_ms"] = _ms(start)
    out["timings_ms"] = timings
    return FastJSONResponse(out)


@router.post("/sessions/{session_id}/frame", response_model=FrameOut, responses=_BODY_ERRORS)
async def frame(session_id: str, body: FrameIn, request: Request) -> dict:
    """Redraw the view at a playback time; older frames than the last one drawn are dropped."""
    return await run_in(request.app, "live", _framed, _live(request), _session(request, session_id), body)


def _framed(live: LiveSessions, session: LiveSession, body: FrameIn) -> dict:
    with session.lock:
        if body.seq < session.latest_frame_seq:
            return {"seq": body.seq, "stale": True}
        session.latest_frame_seq = body.seq
        session.view = body.view
        live.draw(session)
        return {"seq": body.seq, "stale": False, "playback": _playback(session)}
