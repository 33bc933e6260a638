"""Issue 28, finding 2: one client's flood of live updates stalled every sync route.

100 connections looping one session's ``/update`` with a rising ``seq`` computed every one of
them (379 of 380 answers were stale, computed all the same), held FastAPI's 40-thread pool,
and ``/health`` took 39.9 s and ``GET /`` 11.4 s. A real uvicorn server in a thread; the
server's call of the update workers is wrapped to count the computations and to hold the first
one until the test lets it go, so the flood is certain to overlap it on any machine.
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest

from app.http import fairness
from idsice_core.mission.scenario import baseline_scenario
from tests.app.threaded_server import hold_the_first_update, threaded_live_server

FLOOD = 60  # more requests at once than FastAPI's shared pool has threads (40)


@pytest.fixture
def server(tmp_path, monkeypatch):
    # the session's turn alone, not the key's fairness, which holds a key's requests beyond its
    # first few before they are read (tests/app/test_fairness.py): here the whole flood gets in
    monkeypatch.setattr(fairness, "MAX_IN_FLIGHT", 10 * FLOOD)
    monkeypatch.setattr(fairness, "BURST", 10.0 * FLOOD)
    with threaded_live_server(tmp_path) as served:
        yield served


def test_a_flood_of_one_session_s_updates_computes_one_at_a_time_and_never_stalls_health(server, monkeypatch):
    server, app = server
    worker = app.state.live.worker
    real = worker.run_update
    release = threading.Event()
    lock = threading.Lock()
    stats = {"sizing": 0, "running": 0, "most": 0}

    def counted(key, part, scenario):
        if part != "sizing":
            return real(key, part, scenario)
        with lock:
            stats["sizing"] += 1
            stats["running"] += 1
            stats["most"] = max(stats["most"], stats["running"])
            first = stats["sizing"] == 1
        try:
            if first:
                release.wait(30)  # the first update computes until the flood is all in
            return real(key, part, scenario)
        finally:
            with lock:
                stats["running"] -= 1

    monkeypatch.setattr(worker, "run_update", counted)
    base = baseline_scenario().to_json_dict()
    with httpx.Client(base_url=server, timeout=60) as http:
        session = http.post("/live/sessions").json()["session_id"]

    def update(seq: int) -> dict:
        scenario = {**base, "spacecraft": {**base["spacecraft"], "sail_scale": 1.0 + seq * 1e-3}}  # a cache miss each
        with httpx.Client(base_url=server, timeout=60) as c:
            r = c.post(f"/live/sessions/{session}/update", json={"seq": seq, "scenario": scenario})
        assert r.status_code == 200, r.text
        return r.json()

    with ThreadPoolExecutor(FLOOD) as pool:
        futures = [pool.submit(update, 1)]
        deadline = time.monotonic() + 30
        while stats["sizing"] == 0:
            assert time.monotonic() < deadline, "the first update never computed"
            time.sleep(0.01)
        futures += [pool.submit(update, seq) for seq in range(2, FLOOD + 2)]
        with httpx.Client(base_url=server, timeout=5) as probe:  # a probe that waits 5 s has failed (was 39.9 s, 11.4 s)
            deadline = time.monotonic() + 30
            while probe.get(f"/live/sessions/{session}").json()["latest_seq"] != FLOOD + 1:  # the whole flood is in
                assert time.monotonic() < deadline
                time.sleep(0.05)
            assert probe.get("/api/v1/health").status_code == 200
            assert probe.get("/").status_code == 200 and b"<html" in probe.get("/").content[:300].lower()
            assert probe.post("/live/sessions").status_code == 200
        held = stats["running"]
        release.set()
        answers = [f.result() for f in futures]
    assert held == 1  # the first update was still computing while the flood waited
    assert stats["most"] == 1  # at most one update of the session computes at a time
    # the first (overtaken while it computed) and the newest computed; the 59 between were dropped unseen
    assert stats["sizing"] == 2
    assert [a["seq"] for a in answers if not a["stale"]] == [FLOOD + 1]


def test_an_invalid_update_is_a_422_at_once_and_overtakes_nothing(server, monkeypatch):
    """Invalid input gets its 422 naming the field, stale or not (the schema fuzzer's contract):
    updates with an invalid scenario sent while a valid one computes are refused at once, without
    waiting for the session's turn, and do not make the valid one stale."""
    server, app = server
    started, release = hold_the_first_update(app, monkeypatch)
    base = baseline_scenario().to_json_dict()
    invalid = {**base, "spacecraft": {**base["spacecraft"], "sail_scale": -1.0}}
    with httpx.Client(base_url=server, timeout=60) as http:
        session = http.post("/live/sessions").json()["session_id"]

    def update(seq: int, scenario: dict) -> httpx.Response:
        with httpx.Client(base_url=server, timeout=60) as c:
            return c.post(f"/live/sessions/{session}/update", json={"seq": seq, "scenario": scenario})

    with ThreadPoolExecutor(2) as pool:
        first = pool.submit(update, 1, base)
        assert started.wait(30), "the first update never computed"
        refused = [update(seq, invalid) for seq in (2, 3, 0)]  # newer, newer, older: each refused at once
        with httpx.Client(base_url=server, timeout=5) as probe:
            latest = probe.get(f"/live/sessions/{session}").json()["latest_seq"]
        still_computing = not first.done()
        release.set()
        answer = first.result()
    assert still_computing and latest == 1
    for r in refused:
        assert r.status_code == 422
        assert r.json()["detail"][0]["loc"][:4] == ["body", "scenario", "spacecraft", "sail_scale"]
    assert answer.status_code == 200 and answer.json()["stale"] is False
