"""Live sessions (one per dashboard tab) and the cache of their results.

A :class:`LiveSession` holds one tab's state: the newest sequence numbers it has seen, its
scenario and view, and the recorded runs its 3D view plays back. :class:`LiveSessions` keeps
them (the least recently used is dropped beyond ``max_sessions``), with one
:class:`ResultCache` shared by all tabs: the results are immutable outputs of pure core
functions, keyed by the part's declared inputs
(:data:`idsice_core.mission.evaluate.PART_SPECS`), so every tab that shows the same inputs
reuses one computation.
"""

from __future__ import annotations

import asyncio
import json
import secrets
import threading
import time
from collections import OrderedDict
from concurrent.futures import Future, InvalidStateError
from dataclasses import dataclass, field

from app.scene.playback import AttitudePlayback, DeorbitPlayback, frame_for
from idsice_core.mission.evaluate import PART_SPECS
from idsice_core.mission.evaluate_inputs import configuration
from idsice_core.mission.scenario import Scenario

from .models import ViewState

#: Most live sessions kept at once; the least recently used is dropped beyond this.
MAX_SESSIONS = 64
#: Scenario fields that change the drawn geometry (a recorded attitude run of another design
#: must not be played back on this one).
GEOMETRY_INPUTS = ("spacecraft", "frame.tube_inner_radius_m", "frame.wall_thickness_m")


def inputs_key(scenario: Scenario, *paths: str) -> str:
    """Canonical text of the scenario fields at the dotted ``paths`` (a part's inputs)."""
    data = scenario.to_json_dict()
    picked = {}
    for path in paths:
        value = data
        for part in path.split("."):
            value = value[part]
        picked[path] = value
    return json.dumps(picked, sort_keys=True)


def part_key(part: str, scenario: Scenario) -> str:
    """The cache key of ``part`` for ``scenario``: its declared inputs' values.

    A part's ``refreshed`` fields are left out: a change of them alone reruns only its cheap
    ``refresh`` (the sizing's frame check for the gas load,
    :func:`idsice_core.mission.evaluate_builders.with_frame_gas`), not the part.
    """
    spec = PART_SPECS[part]
    return inputs_key(scenario, *(path for path in spec.inputs if path not in spec.refreshed))


@dataclass
class LiveSession:
    """The state of one dashboard tab (its own lock: FastAPI runs handlers in threads)."""

    session_id: str
    owner: str | None = None  # the access key's owner id that made it (a team server), else None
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
    #: Held by the update that computes (one at a time per session; the others wait in the event loop).
    update_turn: asyncio.Lock = field(default_factory=asyncio.Lock)

    def admit(self, seq: int) -> bool:
        """Record ``seq``; False if a newer state has already been seen (the request is stale)."""
        with self.lock:
            if seq < self.latest_seq:
                return False
            self.latest_seq = seq
            self.last_used = time.monotonic()
            return True

    def refine_current(self, seq: int) -> bool:
        """False if ``seq`` belongs to a scenario that a newer one has replaced."""
        with self.lock:
            return seq >= self.scenario_seq

    admit_refine = refine_current


class ResultCache:
    """Bounded, thread-safe memo of the parts' results by their inputs, shared by the sessions.

    A key being computed by one request is waited for, not computed twice. Each part keeps
    its own ``max_entries_per_part`` most recent results: the cheap linear responses of many
    tabs' sliders (dozens a second under load) do not push out the costly ones (Fig. 14, the
    de-orbit track), which a single shared LRU of 128 did.
    """

    def __init__(self, max_entries_per_part: int = 32) -> None:
        self._max = max_entries_per_part
        self._lock = threading.Lock()
        self._results: dict[str, OrderedDict[str, object]] = {}
        self._running: dict[tuple[str, str], threading.Event] = {}
        self._inflight: dict[tuple[str, str], list] = {}  # (part, key) -> [future, waiters] (get_async)

    def get(self, part: str, key: str, compute) -> tuple[object, bool]:
        """(result, reused) of ``part`` for inputs ``key``; ``compute()`` if not known yet."""
        item = (part, key)
        while True:
            with self._lock:
                if (hit := self._recall(part, key)) is not None:
                    return hit
                running = self._running.get(item)
                if running is None:
                    running = self._running[item] = threading.Event()
                    break
            running.wait()  # another request computes it; if it failed, try ourselves
        try:
            result = compute()
            self._remember(part, key, result)
            return result, False
        finally:
            with self._lock:
                self._running.pop(item, None)
            running.set()

    def lookup(self, part: str, key: str):
        """``part``'s result for ``key`` if known (now its most recent), else None."""
        with self._lock:
            hit = self._recall(part, key)
        return None if hit is None else hit[0]

    def remember(self, part: str, key: str, result) -> None:
        """Keep ``result`` as ``part``'s for ``key``."""
        self._remember(part, key, result)

    def known(self, part: str, key: str) -> bool:
        """Whether ``part``'s result for ``key`` is known or under way."""
        with self._lock:
            return key in self._results.get(part, {}) or (part, key) in self._inflight

    def _recall(self, part: str, key: str) -> tuple[object, bool] | None:
        """(result, True) if ``part`` knows ``key`` (now its most recent), else None; the lock is held."""
        known = self._results.setdefault(part, OrderedDict())
        if key not in known:
            return None
        known.move_to_end(key)
        return known[key], True

    def _remember(self, part: str, key: str, result) -> None:
        with self._lock:
            known = self._results.setdefault(part, OrderedDict())
            known[key] = result
            known.move_to_end(key)
            while len(known) > self._max:
                known.popitem(last=False)

    async def get_async(self, part: str, key: str, submit, request=None) -> tuple[object, bool]:
        """(result, reused) of ``part`` for inputs ``key``, for an async route: ``submit()``
        returns a ``concurrent.futures.Future`` of the result (a worker pool's) if none is known
        or under way. Requests asking for the same key share one future; if the client of
        ``request`` disconnects, the future is cancelled once no request waits for it any more
        (:class:`app.http.ClientGone` is raised)."""
        got = await self.get_many_async({part: key}, lambda _: submit(), request)
        value, reused = got[part]
        if isinstance(value, BaseException):
            raise value
        return value, reused

    async def get_many_async(self, items: dict[str, str], submit, request=None) -> dict[str, tuple[object, bool]]:
        """{part: (result or its exception, reused)} of every ``part: key`` of ``items``, all at once:
        ``submit(part)`` returns a ``concurrent.futures.Future`` of a part's result when none is known
        or under way (as :meth:`get_async`, whose futures these share); one wait for all of them
        (if the client of ``request`` disconnects, :class:`app.http.ClientGone` is raised and the
        futures nobody waits for any more are cancelled)."""
        from app.http.errors import wait_or_cancel

        out: dict[str, tuple[object, bool]] = {}
        mine: dict[str, tuple[tuple, list, bool]] = {}
        with self._lock:
            for part, key in items.items():
                if (hit := self._recall(part, key)) is not None:
                    out[part] = hit
                    continue
                item = (part, key)
                entry = self._inflight.get(item)
                first = entry is None
                if first:
                    entry = self._inflight[item] = [submit(part), 0]
                entry[1] += 1
                mine[part] = (item, entry, first)
        for part, (item, entry, first) in mine.items():
            if first:
                # Outside the lock: a future that is already done runs its callback here, at once,
                # and the callback takes the lock (it is not reentrant: the server froze).
                def landed(f, entry=entry, item=item):
                    with self._lock:
                        if self._inflight.get(item) is entry:
                            del self._inflight[item]
                    if not f.cancelled() and f.exception() is None:
                        self._remember(item[0], item[1], f.result())

                entry[0].add_done_callback(landed)
        try:
            futures = [entry[0] for _, entry, _ in mine.values()]
            if request is None:
                import asyncio

                await asyncio.gather(*(asyncio.wrap_future(f) for f in futures), return_exceptions=True)
            else:
                await wait_or_cancel(request, futures, cancel=False)
            for part, (_, entry, _) in mine.items():
                future = entry[0]
                out[part] = (future.exception() if future.exception() is not None else future.result(), False)
            return out
        finally:
            for _, entry, _ in mine.values():
                with self._lock:
                    entry[1] -= 1
                    orphan = entry[1] == 0 and not entry[0].done()
                if orphan:  # nobody waits for it any more: stop its worker
                    entry[0].cancel()


class SharedTask:
    """One worker task that computes several parts together (a group's), as a Future per part.

    ``submit()`` returns the task's Future of ``{part: result or the exception of that part}``;
    it is submitted at the first :meth:`submit` of a part, and each part's Future is settled from
    it. Once every part's Future handed out is cancelled, the task is cancelled too.
    """

    def __init__(self, submit, parts) -> None:
        self._submit = submit
        self.parts = tuple(parts)
        self._lock = threading.Lock()
        self._task: Future | None = None
        self._children: list[Future] = []

    def submit(self, part: str) -> Future:
        child: Future = Future()
        with self._lock:
            if self._task is None:
                self._task = self._submit()
            task = self._task
            self._children.append(child)
        child.add_done_callback(self._child_done)
        task.add_done_callback(lambda f: _settle(child, f, part))
        return child

    def _child_done(self, child: Future) -> None:
        with self._lock:
            every = all(c.cancelled() for c in self._children)
            task = self._task
        if child.cancelled() and every and task is not None:
            task.cancel()


def _settle(child: Future, task: Future, part: str) -> None:
    """Set ``child`` from the group ``task``'s outcome for ``part``."""
    try:
        if task.cancelled():
            child.cancel()
        elif task.exception() is not None:
            child.set_exception(task.exception())
        else:
            value = task.result()[part]
            if isinstance(value, BaseException):
                child.set_exception(value)
            else:
                child.set_result(value)
    except InvalidStateError:
        pass  # the part's waiter cancelled it meanwhile


class LiveSessions:
    """All live sessions of one server, the cache, the refine worker and the viewer hub they
    draw into (None: no 3D view). The hub is anything with ``show(session_id, frame)``,
    ``scenes(session_id)`` and ``port`` (:class:`app.viewer.hub.ViewerHub`)."""

    def __init__(self, hub=None, max_sessions: int = MAX_SESSIONS, worker=None, budget_s: float | None = None,
                 compliance_budget_s: float | None = None) -> None:
        from app.compute.pools import RefineWorker

        self.hub = hub
        self.results = ResultCache()
        self.worker = worker if worker is not None else RefineWorker(budget_s, compliance_budget_s=compliance_budget_s)
        self._max = max_sessions
        self._lock = threading.Lock()
        self._sessions: OrderedDict[str, LiveSession] = OrderedDict()

    def create(self, owner: str | None = None) -> LiveSession:
        session = LiveSession(secrets.token_urlsafe(12), owner)
        with self._lock:
            self._sessions[session.session_id] = session
            while len(self._sessions) > self._max:
                self._sessions.popitem(last=False)
        return session

    def get(self, session_id: str, owner: str | None = None) -> LiveSession | None:
        """The session, or None if there is none with that id (never made, or dropped), or it
        belongs to another access key than ``owner`` (None: a server without keys)."""
        with self._lock:
            session = self._sessions.get(session_id)
            if session is None or (owner is not None and session.owner != owner):
                return None
            self._sessions.move_to_end(session_id)
            return session

    def draw(self, session: LiveSession) -> None:
        """Redraw the session's viewers from its scenario, view state and recorded runs."""
        if self.hub is None or session.scenario is None:
            return
        view = session.view
        frame = frame_for(view.mode, configuration(session.scenario), view.t_s, view=view.view, attitude=session.attitude,
                          deorbit=session.deorbit, exaggeration=view.exaggeration,
                          tube_radius_m=session.scenario.frame.tube_inner_radius_m + session.scenario.frame.wall_thickness_m,
                          frame_ok=session.frame_ok)
        self.hub.show(session.session_id, frame)
