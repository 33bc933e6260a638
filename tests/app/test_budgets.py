"""Issue 17, findings 2 and 7: bounded work per request, cancelled when its client goes, and
shared fairly between clients. A real uvicorn server (in a thread, so that the test can read
its worker pools) with the real app and real worker processes.

The slow request is the issue's: ``POST /deorbit`` with perigee 150 km, apogee 1000 km,
m = 1000 kg, A = 1e-4 m², Cd = 0.01, end 80 km and 60 days (83 s before; ~1 CPU-s a day).
Every wait below is for an event (an answer, a count in the pool); the CPU-time budgets are
set far from the work's cost, so that the order of events does not depend on the machine.
"""

from __future__ import annotations

import json
import socket
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest
import uvicorn

from app.http import fairness
from app.server.main import create_app
from app.settings import Settings
from idsice_core.mission.scenario import baseline_scenario
from tests.app.threaded_server import fairness_guard

pytestmark = pytest.mark.slow


def slow_scenario(max_days: float = 60.0) -> dict:
    d = baseline_scenario().to_json_dict()
    d["orbit"].update(perigee_alt_km=150.0, apogee_alt_km=1000.0)
    d["deorbit"].update(mass_kg=1000.0, area_m2=1e-4, cd=0.01, end_alt_km=80.0, max_days=max_days)
    return d


class ThreadServer:
    """uvicorn serving ``app`` on a free loopback port in a thread (lifespan on)."""

    def __init__(self, app) -> None:
        self.app = app
        self.server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=0, log_level="warning"))
        self.thread = threading.Thread(target=self.server.run, daemon=True)

    def __enter__(self):
        self.thread.start()
        deadline = time.monotonic() + 30
        while not self.server.started and time.monotonic() < deadline:
            time.sleep(0.02)
        self.port = self.server.servers[0].sockets[0].getsockname()[1]
        self.url = f"http://127.0.0.1:{self.port}"
        return self

    def __exit__(self, *exc):
        self.server.should_exit = True
        self.thread.join(timeout=30)


def wait_until(predicate, timeout_s: float = 120.0, what: str = "condition"):
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def raw_post(port: int, path: str, payload: dict) -> socket.socket:
    """Send a POST on a new connection and return the socket, unread (the caller hangs up)."""
    body = json.dumps(payload).encode()
    sock = socket.create_connection(("127.0.0.1", port), timeout=120)
    sock.sendall((f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\n"
                  f"Content-Length: {len(body)}\r\n\r\n").encode() + body)
    return sock


def pool_idle(pool) -> bool:
    with pool._lock:
        return not any(pool._queues.values()) and all(w.task is None for w in pool._workers)


def test_a_slow_deorbit_is_stopped_at_its_budget_naming_the_field(tmp_path):
    settings = Settings(store_dir=tmp_path / "s", studies_dir=tmp_path / "j", evaluate_workers=1, cpu_budget_s=1.0)
    with ThreadServer(create_app(settings)) as srv, httpx.Client(base_url=srv.url, timeout=120) as http:
        r = http.post("/api/v1/deorbit", json=slow_scenario())
        assert r.status_code == 422, r.text[:300]
        [item] = r.json()["detail"]
        assert item["loc"] == ["body", "deorbit", "max_days"] and item["type"] == "budget_exceeded"
        assert item["limit"] == "cpu_budget_s" and "CPU-time budget of 1 s" in item["msg"]
        assert srv.app.state.evaluate_pool.stats["killed_budget"] == 1
        # the worker was replaced: the next request is answered
        assert http.post("/api/v1/sizing", json={}).status_code == 200



def test_the_compliance_monte_carlo_and_the_report_run_within_the_budget_naming_the_samples(tmp_path):
    """The disposal routes merged with issue 16 are evaluating routes too: a Monte Carlo of
    1000 samples (~13 CPU-s) past a 1 s budget is stopped in its worker, and the 422 names
    compliance.samples (in the body, or in the stored scenario for the report)."""
    settings = Settings(store_dir=tmp_path / "s", studies_dir=tmp_path / "j", evaluate_workers=1, cpu_budget_s=30.0,
                        compliance_cpu_budget_s=1.0)
    scenario = baseline_scenario().to_json_dict()
    with ThreadServer(create_app(settings)) as srv, httpx.Client(base_url=srv.url, timeout=120) as http:
        r = http.post("/api/v1/compliance", json=scenario)
        assert r.status_code == 422, r.text[:300]
        [item] = r.json()["detail"]
        assert item["loc"] == ["body", "compliance", "samples"] and item["type"] == "budget_exceeded"
        assert item["limit"] == "compliance_cpu_budget_s" and "IDSICE_COMPLIANCE_CPU_BUDGET_S" in item["msg"]
        stored = http.post("/api/v1/scenarios", json=scenario).json()
        r = http.get(f"/api/v1/scenarios/{stored['id']}/report")
        assert r.status_code == 422 and r.json()["detail"][0]["path"] == "compliance.samples", r.text[:300]
        assert srv.app.state.evaluate_pool.stats["killed_budget"] == 2
        # the ephemeris (one de-orbit, ~0.2 CPU-s) fits the budget, and comes from the pool too
        r = http.get(f"/api/v1/scenarios/{stored['id']}/ephemeris", params={"format": "csv"})
        assert r.status_code == 200 and srv.app.state.evaluate_pool.stats["done"] >= 1

def test_health_and_the_dashboard_answer_while_42_slow_requests_run_and_their_work_stops_when_they_leave(tmp_path):
    settings = Settings(store_dir=tmp_path / "s", studies_dir=tmp_path / "j", evaluate_workers=2, cpu_budget_s=120.0)
    with ThreadServer(create_app(settings)) as srv:
        sockets = [raw_post(srv.port, "/api/v1/deorbit", slow_scenario()) for _ in range(42)]
        pool = None

        def all_in():
            nonlocal pool
            pool = srv.app.state.evaluate_pool
            if pool is None:
                return False
            with pool._lock:
                in_pool = sum(len(q) for q in pool._queues.values()) + sum(w.task is not None for w in pool._workers)
            anonymous = guard._keys.get("anonymous")
            # one anonymous client: its first MAX_IN_FLIGHT requests read and in the pool, the rest held unread
            return in_pool == fairness.MAX_IN_FLIGHT and anonymous is not None and len(anonymous.waiters) == 42 - in_pool
        guard = fairness_guard(srv.app)
        wait_until(all_in, what="8 deorbits in the pool and 34 held")
        with httpx.Client(base_url=srv.url, timeout=30) as http:
            assert http.get("/api/v1/health").status_code == 200
            assert http.get("/").status_code == 200
            session = http.post("/live/sessions", json={}).json()["session_id"]
            update = http.post(f"/live/sessions/{session}/update", json={"seq": 1, "scenario": baseline_scenario().to_json_dict()})
            assert update.status_code == 200 and update.json()["stale"] is False
        assert pool.stats["done"] == 0  # every slow request was still running or waiting
        for sock in sockets:  # the clients leave
            sock.close()
        wait_until(lambda: pool_idle(pool) and guard._keys["anonymous"].idle(), what="the abandoned work to stop")
        stats = pool.stats
        # none finished: the 8 in the pool were stopped, and each held one, given its turn, found its
        # client gone (a quiet 499) or was dropped from the pool as soon as it came in
        assert stats["done"] == 0 and fairness.MAX_IN_FLIGHT <= stats["killed_cancel"] + stats["dropped"] <= 42, stats
        assert stats["killed_cancel"] >= 1  # running ones were stopped, not only queued ones dropped


def test_a_baseline_evaluate_is_not_stuck_behind_three_slow_ones(tmp_path):
    settings = Settings(store_dir=tmp_path / "s", studies_dir=tmp_path / "j", evaluate_workers=2, cpu_budget_s=60.0)
    with ThreadServer(create_app(settings)) as srv:
        answered = []

        def post(name, payload, params=None, headers=None):
            with httpx.Client(base_url=srv.url, timeout=300) as http:
                r = http.post("/api/v1/evaluate", json=payload, params=params, headers=headers)
                answered.append((name, r.status_code))

        with httpx.Client(base_url=srv.url, timeout=30) as http:  # the honest client: a dashboard tab, named by its session
            tab = {"X-Idsice-Session": http.post("/live/sessions").json()["session_id"]}
        with ThreadPoolExecutor(4) as threads:
            # one anonymous client's three slow requests (three connections: one fairness key, issue 28) hold
            # at most the pool's size of its 2 x size places
            slow = [threads.submit(post, f"slow{i}", slow_scenario(), {"parts": "deorbit"}) for i in range(3)]
            wait_until(lambda: srv.app.state.evaluate_pool is not None and srv.app.state.evaluate_pool.stats["started"] >= 2,
                       what="the slow requests to start")
            threads.submit(post, "baseline", {}, None, tab).result()
            assert answered == [("baseline", 200)]  # answered while the three slow ones still ran
            pool = srv.app.state.evaluate_pool
            for f in slow:
                f.cancel()
            with pool._lock:
                for w in pool._workers:
                    if w.task is not None:
                        w.task.future.cancel()  # end the test without waiting for their budgets


def test_one_tabs_slow_refines_do_not_delay_another_tabs_refine(tmp_path):
    settings = Settings(store_dir=tmp_path / "s", studies_dir=tmp_path / "j", cpu_budget_s=60.0)
    with ThreadServer(create_app(settings)) as srv, httpx.Client(base_url=srv.url, timeout=300) as http:
        a = http.post("/live/sessions", json={}).json()["session_id"]
        b = http.post("/live/sessions", json={}).json()["session_id"]
        pool = srv.app.state.live.worker.pool
        answered = []

        def refine(session, seq, scenario, parts):
            with httpx.Client(base_url=srv.url, timeout=300) as c:
                r = c.post(f"/live/sessions/{session}/refine", json={"seq": seq, "scenario": scenario, "parts": parts})
                answered.append((session, seq, r.status_code))

        with ThreadPoolExecutor(3) as threads:
            slow = [threads.submit(refine, a, seq, slow_scenario(60.0 - seq), ["deorbit"]) for seq in (1, 2)]
            wait_until(lambda: pool.stats["started"] >= 1, what="tab A's first refine to start")
            threads.submit(refine, b, 1, baseline_scenario().to_json_dict(), ["attitude"]).result()
            assert answered == [(b, 1, 200)]  # before either of tab A's
            keys = [key for key, _ in pool.started]
            # a tab may hold both refine workers (its parts at once, issue 26), never more: B's quick
            # refine took a worker beside A's long ones (a long task does not count against the size)
            assert b in keys and keys.count(a) <= pool.per_key == pool.size
            for f in slow:
                f.cancel()
            with pool._lock:
                for w in pool._workers:
                    if w.task is not None:
                        w.task.future.cancel()
                for q in pool._queues.values():
                    for t in q:
                        t.future.cancel()
