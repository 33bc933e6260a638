"""``KeyFairness``: each fairness key's requests are handled a few at a time, and at a bounded rate.

The worker pools share their processes fairly between keys (:mod:`app.compute.workers`), but
the server's own event loop answered every request as it came: 100 connections looping one
live session's ``/update`` were answered as fast as the loop could (1000 stale answers a
second, each ~1.7 ms of the loop), and the overtaken ones, released together when the
session's turn came free, kept an honest ``/health`` waiting ~200 ms at a time (issue 28).

This ASGI middleware holds a key's request *before* the application reads it while the key
already has MAX_IN_FLIGHT requests being handled, or has spent its tokens (RATE_PER_S a second,
a burst of BURST). A held request costs nothing but its socket, and the client, waiting for its
answer, sends nothing more on that connection: the key's connections are served a few at a
time, whatever their number. Nothing is refused, so an honest page or program that sends more
than that is slowed, never failed.

The key is the one the pools use (:func:`app.http.errors.fairness_key`): the access key's owner
on a team server; else the live session, named by a ``/live/sessions/{id}/...`` path or by the
page's ``X-Idsice-Session`` header (a session that exists, so made-up ids share one key); else
one key for all anonymous clients. ``/api/v1/health``, ``/live/sessions`` (a new tab) and
everything outside ``/api/`` and ``/live/`` (the pages and their scripts) are never held.
"""

from __future__ import annotations

import asyncio
from collections import OrderedDict, deque

from app.http.errors import fairness_key

#: Requests of one key handled at once; the key's next requests wait, unread. A dashboard tab
#: has at most ~4 in flight (its update, refine, disposal stream and playback frame).
MAX_IN_FLIGHT = 8
#: Requests one key may start a second, sustained, and the burst it may save up: above a
#: dashboard tab's most (an update and a playback frame per animation frame, ~120 a second).
RATE_PER_S = 150.0
BURST = 150.0
#: Keys remembered at most (the idle ones are forgotten first).
MAX_KEYS = 4096
#: Paths never held: the health probe, and the opening of a live session (a new tab's first
#: request, anonymous: it must not wait behind the anonymous key's slow requests; the sessions
#: are bounded by MAX_SESSIONS); and every path outside these prefixes.
EXEMPT_PATHS = frozenset({"/api/v1/health", "/live/sessions"})
HELD_PREFIXES = ("/api/", "/live/")


class _KeyState:
    __slots__ = ("in_flight", "waiters", "tokens", "stamp")

    def __init__(self, now: float) -> None:
        self.in_flight = 0
        self.waiters: deque[asyncio.Future] = deque()
        self.tokens = BURST
        self.stamp = now

    def refill(self, now: float) -> None:
        self.tokens = min(BURST, self.tokens + (now - self.stamp) * RATE_PER_S)
        self.stamp = now

    def idle(self) -> bool:
        return self.in_flight == 0 and not self.waiters


class KeyFairness:
    """ASGI middleware: at most MAX_IN_FLIGHT requests of a key at once, RATE_PER_S a second (module docstring).

    One instance per application, used from its event loop only (no lock needed)."""

    def __init__(self, app) -> None:
        self.app = app
        self._keys: OrderedDict[str, _KeyState] = OrderedDict()
        self.held = 0  # requests that waited their turn (read by the tests)

    async def __call__(self, scope, receive, send):
        path = scope.get("path", "") if scope["type"] == "http" else ""
        if not path.startswith(HELD_PREFIXES) or path in EXEMPT_PATHS:
            await self.app(scope, receive, send)
            return
        app_state = scope.get("app").state if scope.get("app") is not None else None
        key = fairness_key(scope, getattr(app_state, "live", None))
        state = await self._turn(key)
        try:
            await self.app(scope, receive, send)
        finally:
            self._release(state)

    def _state(self, key: str, now: float) -> _KeyState:
        state = self._keys.get(key)
        if state is None:
            if len(self._keys) >= MAX_KEYS:
                for old in [k for k, s in self._keys.items() if s.idle()][: len(self._keys) // 2 or 1]:
                    del self._keys[old]
            state = self._keys[key] = _KeyState(now)
        self._keys.move_to_end(key)
        return state

    async def _turn(self, key: str) -> _KeyState:
        """Wait until ``key`` may start one more request; take its place and a token."""
        loop = asyncio.get_running_loop()
        state = self._state(key, loop.time())
        if state.in_flight >= MAX_IN_FLIGHT or state.waiters:
            self.held += 1
            waiter = loop.create_future()
            state.waiters.append(waiter)
            try:
                await waiter  # _release hands its place over: in_flight stays counted
            except BaseException:
                if waiter in state.waiters:
                    state.waiters.remove(waiter)
                elif not waiter.cancelled():
                    self._release(state)  # handed the place, then cancelled: pass it on
                raise
        else:
            state.in_flight += 1
        state.refill(loop.time())
        state.tokens -= 1.0  # its token reserved: a request in debt waits until the debt is paid
        if state.tokens < 0.0:
            self.held += 1
            try:
                await asyncio.sleep(-state.tokens / RATE_PER_S)
            except BaseException:
                self._release(state)
                raise
        return state

    @staticmethod
    def _release(state: _KeyState) -> None:
        """Hand the request's place to the key's next waiting request, or free it."""
        while state.waiters:
            waiter = state.waiters.popleft()
            if not waiter.done():
                waiter.set_result(None)
                return
        state.in_flight -= 1
