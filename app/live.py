"""Live dashboard sessions: one per browser tab, each tied to its own 3D viewer.

Results are memoised by their inputs (:class:`ResultCache`, shared by the sessions: they
are immutable results of pure functions), so a change recomputes only the parts whose
inputs it touched. Routes (prefix ``/live``):

``POST /live/sessions``
    A new session: ``{session_id, viewer_port, viewer_path}``. The page opens the viewer
    iframe on ``viewer_path`` so that its viser client joins this session only.
``POST /live/sessions/{id}/update``
    The fast path of a control change: ``{seq, scenario, view}`` in, the cheap results out
    (sizing, the linear-LQR attitude response, the Cd profile of Fig. 8), and the session's
    3D view redrawn. An LQR weight recomputes only the linear response.
``POST /live/sessions/{id}/refine``
    The slow parts for the same state: the closed-loop attitude run (Figs. 9-11, AC
    playback), the de-orbit with its solar-activity spread (Fig. 12), the lifetime, and the
    torque-authority curve (Fig. 14).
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

All numbers come from :mod:`idsice_core.evaluate` (the same path as the REST API); this
module only orders, caches per session and routes them.
"""

from __future__ import annotations

import json
import os
import secrets
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field

from idsice_core import evaluate as ev
from idsice_core.environment import cd_face_on_profile
from idsice_core.errors import IdsiceError
from idsice_core.frame import frame_check
from idsice_core.scenario import FrameSpec, Integer, Number, Scenario, SpacecraftSpec

from app.api.errors import field_error
from app.api.models import NOT_JSON, error_responses
from app.viewer.playback import MODES, VIEWS, AttitudePlayback, DeorbitPlayback, frame_for, playback_duration_s

#: Most live sessions kept at once; the least recently used is dropped beyond this.
MAX_SESSIONS = 64
#: Altitudes of the Fig. 8 Cd profile, km.
FIG8_ALTITUDES_KM = np.linspace(150.0, 1000.0, 35)
#: Sail-scale multipliers of the Fig. 14 curve (on the unscaled design).
FIG14_SCALES = np.linspace(0.25, 2.0, 8)

REFINE_PARTS = ("attitude", "deorbit", "track", "lifetime", "authority")
#: Nice levels below the server for the refine worker processes.
REFINE_NICE = 10
#: Refine worker processes: one per core, at most two. The second starts only when two
#: refines overlap (several tabs), so that one tab's closed loop does not queue behind another's.
REFINE_WORKERS = max(1, min(2, os.cpu_count() or 1))
#: Earth-view trajectory: propagator samples kept, and two-body points drawn per interval.
TRACK_SAMPLES = 240
TRACK_SUBSTEPS = 10


class ViewState(BaseModel):
    """What the 3D view shows (not part of the scenario)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    mode: Literal["CS", "DEPLOY", "OF", "AC", "DO"] = "OF"
    view: Literal["spacecraft", "orbit"] = "spacecraft"
    exaggeration: Number = Field(1.0, ge=1.0, le=1000.0, description="multiplies the drawn attitude angles in AC")
    t_s: Number = Field(0.0, ge=0.0, le=1e9, description="playback time, s")


class UpdateIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    seq: Integer = Field(ge=0, description="the page's state sequence number")
    scenario: Scenario
    view: ViewState = ViewState()


class RefineIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    seq: Integer = Field(ge=0)
    scenario: Scenario
    parts: list[Literal["attitude", "deorbit", "track", "lifetime", "authority"]] = Field(default_factory=lambda: list(REFINE_PARTS))


class FrameIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    seq: Integer = Field(ge=0, description="the page's playback-frame counter")
    view: ViewState


def _inputs_key(scenario: Scenario, *paths: str) -> str:
    """Canonical text of the scenario fields at the dotted ``paths`` (a part's inputs)."""
    data = scenario.to_json_dict()
    picked = {}
    for path in paths:
        value = data
        for part in path.split("."):
            value = value[part]
        picked[path] = value
    return json.dumps(picked, sort_keys=True)


#: Scenario fields each live part depends on (a part is recomputed only when they change).
#: The frame's gas load is left out of the sizing inputs: a change of gas alone reruns only
#: the frame check (``_with_gas``), not the torque-authority search.
SIZING_INPUTS = ("spacecraft", "surface", "environment", "attitude.altitude_km", "orbit.perigee_alt_km",
                 *(f"frame.{name}" for name in FrameSpec.model_fields if name != "gas_moles"))
LINEAR_INPUTS = ("spacecraft", "attitude")
FIG8_INPUTS = ("surface", "environment")
REFINE_INPUTS = {
    "attitude": ("spacecraft", "surface", "environment", "attitude", "motor"),
    "deorbit": ("spacecraft", "surface", "environment", "orbit", "deorbit"),
    "lifetime": ("spacecraft", "surface", "environment", "orbit", "deorbit"),
    "track": ("spacecraft", "surface", "environment", "orbit", "deorbit"),
    # Fig. 14 is drawn for the unscaled design: the sail scale only moves the current point.
    "authority": (*(f"spacecraft.{name}" for name in SpacecraftSpec.model_fields if name != "sail_scale"),
                  "surface", "environment", "attitude.altitude_km"),
}
GEOMETRY_INPUTS = ("spacecraft", "frame.tube_inner_radius_m", "frame.wall_thickness_m")


def _with_gas(sizing: dict, scenario: Scenario) -> dict:
    """``sizing`` with its frame check (Eqs. 34-37) redone for the scenario's gas load.

    The design pressure and the geometry are those of ``sizing`` (same inputs by the cache
    key); only ``frame.frame_check`` runs again.
    """
    if sizing["frame"]["gas_moles"] == scenario.frame.gas_moles:
        return sizing
    check = frame_check(ev.configuration(scenario), ev.frame_material(scenario), scenario.frame.gas_moles,
                        sizing["frame"]["design_pressure_Pa"])
    redone = {key: getattr(check, key) for key in sizing["frame"] if hasattr(check, key)}
    return {**sizing, "frame": {**sizing["frame"], **redone}}


@dataclass
class LiveSession:
    """The state of one dashboard tab (its own lock: FastAPI runs handlers in threads)."""

    session_id: str
    lock: threading.Lock = field(default_factory=threading.Lock)
    latest_seq: int = -1
    scenario_seq: int = -1
    latest_frame_seq: int = -1
    scenario: Scenario | None = None
    view: ViewState = field(default_factory=ViewState)
    attitude: AttitudePlayback | None = None
    deorbit: DeorbitPlayback | None = None
    frame_ok: bool | None = None
    last_used: float = field(default_factory=time.monotonic)

    def admit(self, seq: int) -> bool:
        """Record ``seq``; False if a newer state has already been seen (the request is stale)."""
        with self.lock:
            if seq < self.latest_seq:
                return False
            self.latest_seq = seq
            self.last_used = time.monotonic()
            return True

    def admit_refine(self, seq: int) -> bool:
        """False if ``seq`` belongs to a scenario that a newer one has replaced."""
        with self.lock:
            return seq >= self.scenario_seq

    def refine_current(self, seq: int) -> bool:
        with self.lock:
            return seq >= self.scenario_seq



class ResultCache:
    """Bounded, thread-safe memo of the parts' results by their inputs, shared by the sessions.

    Results are immutable JSON dicts of pure core functions, so every tab that shows the
    same inputs (the baseline, typically) reuses one computation. A key being computed by
    one request is waited for, not computed twice. Each part keeps its own
    ``max_entries_per_part`` most recent results: the cheap linear responses of many tabs'
    sliders (dozens a second under load) do not push out the costly ones (Fig. 14, the
    de-orbit track), which a single shared LRU of 128 did.
    """

    def __init__(self, max_entries_per_part: int = 32) -> None:
        self._max = max_entries_per_part
        self._lock = threading.Lock()
        self._results: dict[str, OrderedDict[str, dict]] = {}
        self._running: dict[tuple[str, str], threading.Event] = {}

    def get(self, part: str, key: str, compute) -> tuple[dict, bool]:
        """(result, reused) of ``part`` for inputs ``key``; ``compute()`` if not known yet."""
        item = (part, key)
        while True:
            with self._lock:
                known = self._results.setdefault(part, OrderedDict())
                if key in known:
                    known.move_to_end(key)
                    return known[key], True
                running = self._running.get(item)
                if running is None:
                    running = self._running[item] = threading.Event()
                    break
            running.wait()  # another request computes it; if it failed, try ourselves
        try:
            result = compute()
            with self._lock:
                known[key] = result
                while len(known) > self._max:
                    known.popitem(last=False)
            return result, False
        finally:
            with self._lock:
                self._running.pop(item, None)
            running.set()


class RefineWorker:
    """Worker processes for the slow parts (closed loop, de-orbit, lifetime, Fig. 14): one, and
    a second (REFINE_WORKERS) only while refines of several tabs overlap.

    They run outside the server process so that they never hold its GIL while an
    ``/update`` for a slider is being answered. A refine checks before each part whether a
    newer scenario has replaced its own, so overtaken work is not started (and a part in
    flight is dropped when it returns).
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._pool = None

    def _executor(self):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        from app.batch.backends import init_worker

        with self._lock:
            if self._pool is None:
                # Lower priority: on a busy machine the slider's fast path gets the CPU first.
                # The worker exits with the server, however the server ends (see init_worker).
                self._pool = ProcessPoolExecutor(max_workers=REFINE_WORKERS, mp_context=multiprocessing.get_context("spawn"),
                                                 initializer=init_worker, initargs=(REFINE_NICE, os.getpid()))
            return self._pool

    def start(self) -> None:
        """Start the worker now (imports take ~1 s) instead of at the first refine."""
        self._executor().submit(compute_part, "warm-up", {}).result()

    def run(self, part: str, scenario: Scenario) -> dict:
        status, value, parameter = self._executor().submit(compute_part, part, scenario.to_json_dict()).result()
        if status == "error":
            raise IdsiceError(value, parameter=parameter)
        return value

    def close(self) -> None:
        with self._lock:
            pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=False, cancel_futures=True)



def compute_part(part: str, scenario_json: dict) -> tuple[str, object, str | None]:
    """Worker-process entry: ("ok", result, None) or ("error", message, parameter)."""
    if part == "warm-up":
        return "ok", None, None
    try:
        scenario = Scenario.model_validate(scenario_json)
        special = {"authority": authority_curve, "track": deorbit_track}
        result = special[part](scenario) if part in special else ev.evaluate(scenario, [part])[part]
        return "ok", result, None
    except IdsiceError as exc:
        return "error", str(exc), exc.parameter


class LiveSessions:
    """All live sessions of one server, and the viewer hub they draw into (None: no 3D view)."""

    def __init__(self, hub=None, max_sessions: int = MAX_SESSIONS) -> None:
        self.hub = hub
        self.results = ResultCache()
        self.worker = RefineWorker()
        self._max = max_sessions
        self._lock = threading.Lock()
        self._sessions: OrderedDict[str, LiveSession] = OrderedDict()

    def create(self) -> LiveSession:
        session = LiveSession(secrets.token_urlsafe(12))
        with self._lock:
            self._sessions[session.session_id] = session
            while len(self._sessions) > self._max:
                self._sessions.popitem(last=False)
        return session

    def get(self, session_id: str) -> LiveSession:
        with self._lock:
            session = self._sessions.get(session_id)
            if session is None:
                raise field_error(404, ["path", "session_id"], f"unknown live session {session_id!r}: create one with POST /live/sessions")
            self._sessions.move_to_end(session_id)
            return session

    def draw(self, session: LiveSession) -> None:
        """Redraw the session's viewers from its scenario, view state and recorded runs."""
        if self.hub is None or session.scenario is None:
            return
        view = session.view
        frame = frame_for(view.mode, ev.configuration(session.scenario), view.t_s, view=view.view, attitude=session.attitude,
                          deorbit=session.deorbit, exaggeration=view.exaggeration,
                          tube_radius_m=session.scenario.frame.tube_inner_radius_m + session.scenario.frame.wall_thickness_m,
                          frame_ok=session.frame_ok)
        self.hub.show(session.session_id, frame)


router = APIRouter(prefix="/live", tags=["live dashboard"])

_SESSION_ERRORS = error_responses({404: "no live session with that id (create one with POST /live/sessions)"})
_BODY_ERRORS = {**_SESSION_ERRORS, **error_responses({422: "invalid request; loc names the field", **NOT_JSON})}


def _sessions(request: Request) -> LiveSessions:
    return request.app.state.live


def _ms(start: float) -> float:
    return round((time.perf_counter() - start) * 1e3, 3)


def _playback(session: LiveSession) -> dict:
    return {"duration_s": playback_duration_s(session.view.mode, session.view.view, session.attitude, session.deorbit)}


@router.get("/sessions/{session_id}", responses=_SESSION_ERRORS)
def session_status(session_id: str, request: Request) -> dict:
    """What the session's viewers show: how many are connected and each one's caption."""
    live = _sessions(request)
    session = live.get(session_id)
    scenes = live.hub.scenes(session_id) if live.hub is not None else []
    captions = [scene.last_frame.caption for scene in scenes if scene.last_frame is not None]
    with session.lock:
        return {"session_id": session_id, "latest_seq": session.latest_seq, "viewers": len(scenes), "viewer_captions": captions,
                "mode": session.view.mode, "view": session.view.view}


@router.post("/sessions")
def create_session(request: Request) -> dict:
    """Start a live session for one browser tab."""
    live = _sessions(request)
    session = live.create()
    port = live.hub.port if live.hub is not None else None
    return {"session_id": session.session_id, "viewer_port": port, "viewer_path": f"/session/{session.session_id}",
            "modes": list(MODES), "views": list(VIEWS)}


def fig8_profile(scenario: Scenario) -> dict:
    """Fig. 8: face-on Cd (Eq. 28) against altitude in the scenario's atmosphere."""
    altitudes_m = FIG8_ALTITUDES_KM * 1e3
    cd = cd_face_on_profile(altitudes_m, ev.surface_model(scenario), ev.space_weather(scenario),
                            model=scenario.environment.atmosphere, time=ev.epoch(scenario))
    return {"altitude_km": FIG8_ALTITUDES_KM.tolist(), "cd": np.asarray(cd, float).tolist()}


def linear_attitude(scenario: Scenario) -> dict:
    """The linear LQR response (the live settle time and the first Euler/torque curves)."""
    from idsice_core.attitude import linear_response

    case = ev.attitude_case(scenario)
    response = linear_response(case.inertia_kgm2, case.orbital_rate_rad_s, case.initial_euler_rad, case.initial_rates_rad_s,
                               duration_s=case.duration_s, step_s=case.control_period_s, weights=case.weights, horizon=case.horizon)
    idx = ev.sample_indices(len(response.t_s), scenario.attitude.series_points)
    return {
        "linear_settle_s": response.settle_s,
        "linear_peak_torque_Nm": response.peak_torque_Nm,
        "t_s": response.t_s[idx].tolist(),
        "euler_deg": np.degrees(response.euler_rad[idx]).tolist(),
        "torque_Nm": response.torque_Nm[idx].tolist(),
    }


class FastJSONResponse(JSONResponse):
    """JSON straight from plain dicts and lists (the core's results are already JSON types).

    Returning a Response skips FastAPI's per-element ``jsonable_encoder`` walk, which costs
    several ms on the ~300-point series of a live update.
    """

    def render(self, content) -> bytes:
        return json.dumps(content, separators=(",", ":"), allow_nan=False).encode("utf-8")


@router.post("/sessions/{session_id}/update", response_class=FastJSONResponse, responses=_BODY_ERRORS)
def update(session_id: str, body: UpdateIn, request: Request) -> dict:
    """Fast results for a control change, and the 3D view redrawn (see the module docstring)."""
    start = time.perf_counter()
    live = _sessions(request)
    session = live.get(session_id)
    if not session.admit(body.seq):
        return {"seq": body.seq, "stale": True}
    scenario = body.scenario
    timings: dict[str, float] = {}
    out: dict = {"seq": body.seq, "stale": False}
    errors: dict[str, str] = {}
    for part, inputs, compute in (
        ("sizing", SIZING_INPUTS, lambda: ev.evaluate_sizing(scenario)),  # frame gas: see _with_gas
        ("attitude_linear", LINEAR_INPUTS, lambda: linear_attitude(scenario)),
        ("fig8", FIG8_INPUTS, lambda: fig8_profile(scenario)),
    ):
        t0 = time.perf_counter()
        try:
            out[part], reused = live.results.get(part, _inputs_key(scenario, *inputs), compute)
        except (IdsiceError, ImportError) as exc:
            errors[part] = _failure(part, exc)
            reused = False
        timings[part] = 0.0 if reused else _ms(t0)
    if "sizing" in out:
        out["sizing"] = _with_gas(out["sizing"], scenario)
    out["errors"] = errors
    with session.lock:
        if body.seq != session.latest_seq:
            return {"seq": body.seq, "stale": True}
        geometry_changed = session.scenario is None or _inputs_key(session.scenario, *GEOMETRY_INPUTS) != _inputs_key(scenario, *GEOMETRY_INPUTS)
        if session.scenario is None or session.scenario != scenario:
            session.scenario_seq = body.seq
        session.scenario, session.view = scenario, body.view
        session.frame_ok = out["sizing"]["frame"]["ok"] if "sizing" in out else None
        if geometry_changed:
            session.attitude = None  # a recorded run of another design must not be played back on this one
        t0 = time.perf_counter()
        live.draw(session)
        timings["view"] = _ms(t0)
    out["playback"] = _playback(session)
    out["scenario"] = scenario.to_json_dict()
    out["server_ms"] = _ms(start)
    out["timings_ms"] = timings
    return FastJSONResponse(out)


@router.post("/sessions/{session_id}/refine", response_class=FastJSONResponse, responses=_BODY_ERRORS)
def refine(session_id: str, body: RefineIn, request: Request) -> dict:
    """Slow results for the state ``seq``; stops early (``stale``) once a newer state arrives."""
    start = time.perf_counter()
    live = _sessions(request)
    session = live.get(session_id)
    if not session.admit_refine(body.seq):
        return {"seq": body.seq, "stale": True}
    scenario = body.scenario
    out: dict = {"seq": body.seq, "stale": False}
    timings: dict[str, float] = {}
    errors: dict[str, str] = {}
    for part in REFINE_PARTS:
        if part not in body.parts:
            continue
        if not session.refine_current(body.seq):
            return {"seq": body.seq, "stale": True}
        t0 = time.perf_counter()
        try:
            key = _inputs_key(scenario, *REFINE_INPUTS[part])
            out[part], _ = live.results.get(part, key, lambda p=part: live.worker.run(p, scenario))
        except Exception as exc:  # noqa: BLE001 - one part failing must not hide the others; the page shows why
            errors[part] = _failure(part, exc)
        timings[part] = _ms(t0)
    with session.lock:
        if body.seq < session.scenario_seq or (session.scenario is not None and session.scenario != scenario):
            return {"seq": body.seq, "stale": True}  # the view shows a newer scenario: keep its runs
        if "attitude" in out:
            session.attitude = attitude_playback(out["attitude"])
        if "track" in out:
            session.deorbit = DeorbitPlayback(np.asarray(out["track"]["t_s"]), np.asarray(out["track"]["position_m"]))
        live.draw(session)
    out.pop("track", None)  # drawn in the 3D view; the page does not need the positions
    out["errors"] = errors
    out["playback"] = _playback(session)
    out["server_ms"] = _ms(start)
    out["timings_ms"] = timings
    return FastJSONResponse(out)


@router.post("/sessions/{session_id}/frame", responses=_BODY_ERRORS)
def frame(session_id: str, body: FrameIn, request: Request) -> dict:
    """Redraw the view at a playback time; older frames than the last one drawn are dropped."""
    live = _sessions(request)
    session = live.get(session_id)
    with session.lock:
        if body.seq < session.latest_frame_seq:
            return {"seq": body.seq, "stale": True}
        session.latest_frame_seq = body.seq
        session.view = body.view
        live.draw(session)
        return {"seq": body.seq, "stale": False, "playback": _playback(session)}


def _failure(part: str, exc: Exception) -> str:
    """Why a part has no result: the core's message (naming the field), or a missing core model."""
    if isinstance(exc, ImportError):
        return f"{part}: the core model is not installed ({exc})"
    if not isinstance(exc, IdsiceError):
        return f"{part}: internal error {type(exc).__name__}: {exc}"
    return f"{exc.parameter or part}: {exc}"


def authority_curve(scenario: Scenario) -> dict:
    """Fig. 14: maximum torque per axis and Eq. (38) against sail scale, for the unscaled design.

    The curve does not depend on the scenario's own sail scale; the page marks the current
    design with the sizing's maximum torque.
    """
    from idsice_core import authority

    base = scenario.model_copy(update={"spacecraft": scenario.spacecraft.model_copy(update={"sail_scale": 1.0})})
    config = ev.configuration(base)
    surface = ev.surface_model(scenario)
    flow = ev.flow_at(scenario, 1e3 * scenario.attitude.altitude_km, surface)
    curve = authority.torque_vs_sail_scale(config, flow, surface, FIG14_SCALES)
    return {
        "sail_scale": curve.scales.tolist(), "area_m2": curve.area_m2.tolist(),
        "max_torque_Nm": curve.max_torque_Nm.tolist(), "eq38_Nm": curve.eq38_Nm.tolist(),
    }


def attitude_playback(result: dict) -> AttitudePlayback:
    series = result["series"]
    return AttitudePlayback(np.asarray(series["t_s"], float), np.radians(series["euler_deg"]), np.radians(series["deltas_deg"]))


def deorbit_track(scenario: Scenario) -> dict:
    """The de-orbit trajectory for the Earth view, from the core's propagation.

    The propagator's ECI states are thinned to TRACK_SAMPLES and each interval is filled
    with TRACK_SUBSTEPS points of the two-body arc from its start (``orbit.kepler_arcs``),
    so the drawn path is smooth even where the integrator took long steps.
    """
    from idsice_core.orbit import kepler_arcs, propagate_deorbit

    series = propagate_deorbit(ev.deorbit_case(scenario)).series
    idx = ev.sample_indices(len(series.t_s), TRACK_SAMPLES)
    t, r, v = series.t_s[idx], series.position_m[idx], series.velocity_m_s[idx]
    dt = np.diff(t)[:, None] * (np.arange(TRACK_SUBSTEPS) / TRACK_SUBSTEPS)[None, :]
    arcs = kepler_arcs(r[:-1], v[:-1], dt)[0]
    points = np.concatenate([arcs.reshape(-1, 3), r[-1:]])
    times = np.concatenate([(t[:-1, None] + dt).reshape(-1), t[-1:]])
    return {"t_s": times.tolist(), "position_m": points.tolist()}
