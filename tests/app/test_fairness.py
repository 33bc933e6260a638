"""``app.http.fairness.KeyFairness``: a key's requests a few at a time and at a bounded rate (issue 28).

The middleware wraps a toy ASGI application whose requests wait until the test lets them go,
so what is held and what runs is seen directly; then the real server: one live session's 40
connections, held beyond MAX_IN_FLIGHT, while another session and ``/health`` go straight through.
"""

from __future__ import annotations

import asyncio
import time
from concurrent.futures import ThreadPoolExecutor
from types import SimpleNamespace

import httpx
import pytest

from app.http import fairness
from app.http.fairness import KeyFairness
from app.server.main import create_app
from app.settings import Settings
from tests.app.threaded_server import fairness_guard, hold_the_first_update, threaded_live_server


class Sessions:
    """Stands for the application's live sessions: the ids in ``known`` exist."""

    def __init__(self, known) -> None:
        self.known = set(known)

    def get(self, session_id, owner=None):
        return object() if session_id in self.known else None


class Gate:
    """A toy ASGI application: each request waits for ``release``; ``running`` counts them by path."""

    def __init__(self) -> None:
        self.release = asyncio.Event()
        self.running: dict[str, int] = {}
        self.most: dict[str, int] = {}
        self.state = SimpleNamespace(live=Sessions({"a", "b"}))

    async def __call__(self, scope, receive, send):
        key = scope["path"]
        self.running[key] = self.running.get(key, 0) + 1
        self.most[key] = max(self.most.get(key, 0), self.running[key])
        try:
            await self.release.wait()
        finally:
            self.running[key] -= 1


def _scope(app, path: str, headers=()) -> dict:
    return {"type": "http", "path": path, "headers": list(headers), "app": app, "state": {"owner": None}}


def test_a_key_runs_at_most_max_in_flight_requests_and_another_key_is_not_held():
    async def scenario():
        gate = Gate()
        guard = KeyFairness(gate)
        a = [asyncio.ensure_future(guard(_scope(gate, "/live/sessions/a/update"), None, None)) for _ in range(30)]
        await asyncio.sleep(0.05)
        ran_a = gate.running["/live/sessions/a/update"]
        b = asyncio.ensure_future(guard(_scope(gate, "/live/sessions/b/update"), None, None))
        health = asyncio.ensure_future(guard(_scope(gate, "/api/v1/health"), None, None))
        await asyncio.sleep(0.05)
        ran_b, ran_health = gate.running.get("/live/sessions/b/update", 0), gate.running.get("/api/v1/health", 0)
        gate.release.set()
        await asyncio.gather(*a, b, health)
        return ran_a, ran_b, ran_health, gate.most["/live/sessions/a/update"], guard.held

    ran_a, ran_b, ran_health, most_a, held = asyncio.run(scenario())
    assert ran_a == fairness.MAX_IN_FLIGHT  # 8 of session a's 30 run; 22 wait, unread
    assert most_a == fairness.MAX_IN_FLIGHT  # and never more, as the held ones take their turns
    assert ran_b == 1 and ran_health == 1  # another session, and the health probe, are never held
    assert held >= 30 - fairness.MAX_IN_FLIGHT


def test_made_up_session_ids_share_the_anonymous_key():
    """A client that invents a session id per request gets no key of its own: its requests are
    anonymous ones, held together with the page header's and the REST clients' that name none."""
    async def scenario():
        gate = Gate()
        guard = KeyFairness(gate)
        paths = [f"/live/sessions/made-up-{i}/update" for i in range(20)]
        tasks = [asyncio.ensure_future(guard(_scope(gate, p), None, None)) for p in paths]
        rest = asyncio.ensure_future(guard(_scope(gate, "/api/v1/evaluate", [(b"x-idsice-session", b"nope")]), None, None))
        named = asyncio.ensure_future(guard(_scope(gate, "/api/v1/evaluate", [(b"x-idsice-session", b"a")]), None, None))
        await asyncio.sleep(0.05)
        running = sum(gate.running.get(p, 0) for p in paths) + gate.running.get("/api/v1/evaluate", 0)
        gate.release.set()
        await asyncio.gather(*tasks, rest, named)
        return running

    # 8 anonymous ones at once, and the request of session a (named in the header)
    assert asyncio.run(scenario()) == fairness.MAX_IN_FLIGHT + 1


def test_a_key_past_its_burst_waits_for_its_next_token(monkeypatch):
    monkeypatch.setattr(fairness, "BURST", 5.0)
    monkeypatch.setattr(fairness, "RATE_PER_S", 0.001)  # the sixth token in 1000 s

    async def scenario():
        gate = Gate()
        gate.release.set()
        guard = KeyFairness(gate)
        for _ in range(5):
            await guard(_scope(gate, "/api/v1/evaluate"), None, None)
        sixth = asyncio.ensure_future(guard(_scope(gate, "/api/v1/evaluate"), None, None))
        other = asyncio.ensure_future(guard(_scope(gate, "/live/sessions/a/update"), None, None))
        await asyncio.sleep(0.1)
        waiting, other_done = not sixth.done(), other.done()
        sixth.cancel()
        with pytest.raises(asyncio.CancelledError):
            await sixth
        state = guard._keys["anonymous"]
        return waiting, other_done, state.in_flight, gate.most["/api/v1/evaluate"]

    waiting, other_done, in_flight, most = asyncio.run(scenario())
    assert waiting and other_done  # the anonymous key waits for its token; session a has its own
    assert in_flight == 0  # the cancelled request gave its place back
    assert most == 1


def test_a_cancelled_waiter_passes_its_place_on():
    async def scenario():
        gate = Gate()
        guard = KeyFairness(gate)
        first = [asyncio.ensure_future(guard(_scope(gate, "/api/v1/evaluate"), None, None)) for _ in range(fairness.MAX_IN_FLIGHT)]
        waiting = [asyncio.ensure_future(guard(_scope(gate, "/api/v1/evaluate"), None, None)) for _ in range(3)]
        await asyncio.sleep(0.05)
        waiting[0].cancel()
        gate.release.set()
        await asyncio.gather(*first, waiting[1], waiting[2])
        return guard._keys["anonymous"].in_flight, waiting[0].cancelled()

    in_flight, cancelled = asyncio.run(scenario())
    assert cancelled and in_flight == 0  # every place given back, none lost to the cancel


@pytest.fixture
def server(tmp_path):
    with threaded_live_server(tmp_path) as served:
        yield served


def test_one_session_s_40_connections_are_served_a_few_at_a_time_while_others_go_through(server, monkeypatch):
    """The real server: 40 connections of session A send updates while A's first one computes
    (held in the update worker's call); at most MAX_IN_FLIGHT of A's requests are read, the others
    are held unread, and session B's update and /health answer at once."""
    url, app = server
    started, release = hold_the_first_update(app, monkeypatch)
    from idsice_core.mission.scenario import baseline_scenario

    base = baseline_scenario().to_json_dict()
    with httpx.Client(base_url=url, timeout=60) as http:
        a, b = (http.post("/live/sessions").json()["session_id"] for _ in range(2))

    def update(session: str, seq: int) -> httpx.Response:
        scenario = {**base, "spacecraft": {**base["spacecraft"], "sail_scale": 1.0 + seq * 1e-3}}
        with httpx.Client(base_url=url, timeout=60) as c:
            return c.post(f"/live/sessions/{session}/update", json={"seq": seq, "scenario": scenario})

    guard = fairness_guard(app)
    assert isinstance(guard, KeyFairness)
    with ThreadPoolExecutor(41) as pool:
        first = pool.submit(update, a, 1)
        assert started.wait(30)
        state = guard._keys[f"session:{a}"]
        rest = []
        for seq in range(2, 41):  # in order, each one in before the next: each is the newest, none stale at once
            rest.append(pool.submit(update, a, seq))
            deadline = time.monotonic() + 30
            while state.in_flight + len(state.waiters) < seq:
                assert time.monotonic() < deadline, (seq, state.in_flight, len(state.waiters))
                time.sleep(0.005)
        assert (state.in_flight, len(state.waiters)) == (fairness.MAX_IN_FLIGHT, 40 - fairness.MAX_IN_FLIGHT)
        other = update(b, 1000)  # another design: not the cached result A computes
        with httpx.Client(base_url=url, timeout=5) as probe:
            health = probe.get("/api/v1/health")
        assert not first.done()  # A's first update still computes: B did not wait for it
        release.set()
        answers = [first.result()] + [f.result() for f in rest]
    assert other.status_code == 200 and not other.json()["stale"] and health.status_code == 200
    assert all(r.status_code == 200 for r in answers)
    assert [r.json()["seq"] for r in answers if not r.json()["stale"]] == [40]  # the newest state computed; the rest dropped



def test_a_client_gone_while_its_request_was_held_is_answered_quietly(tmp_path, caplog):
    """A held request whose client hung up meanwhile (the attack bench's slow de-orbits, sent
    again every 10 s) finds no body to read: a 499 that nobody reads, not a 500 and a traceback
    in the log for each (197 in 50 s of the bench)."""
    app = create_app(Settings(store_dir=tmp_path / "scenarios", evaluate_workers=0))
    sent = []

    async def receive():
        return {"type": "http.disconnect"}

    async def send(message):
        sent.append(message)

    scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1", "method": "POST", "scheme": "http",
             "path": "/api/v1/evaluate", "raw_path": b"/api/v1/evaluate", "query_string": b"", "root_path": "",
             "headers": [(b"host", b"127.0.0.1"), (b"content-type", b"application/json"), (b"content-length", b"100")],
             "client": ("127.0.0.1", 5000), "server": ("127.0.0.1", 8000)}
    try:
        with caplog.at_level("ERROR"):
            asyncio.run(app(scope, receive, send))
    finally:
        app.state.live.worker.close()
    assert sent[0]["type"] == "http.response.start" and sent[0]["status"] == 499
    assert not [r for r in caplog.records if r.levelname == "ERROR"]
