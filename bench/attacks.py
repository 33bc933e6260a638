"""The attacks of bench/bench_attack.py (its docstring lists them): each a function
``attack_NAME(url, stop, counts)`` that runs until ``stop`` is set and counts what it did in
``counts[NAME]``; :data:`ATTACKS` by name."""

from __future__ import annotations

import json
import socket
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

import httpx  # noqa: E402

from tests.app.test_budgets import slow_scenario  # noqa: E402
from tests.app.test_studies_bounded import big_study  # noqa: E402


def _port(url: str) -> int:
    return int(url.rsplit(":", 1)[1])


def attack_deorbit(url, stop, counts):
    body = json.dumps(slow_scenario()).encode()
    port = _port(url)
    while not stop.is_set():
        socks = []
        for _ in range(42):
            s = socket.create_connection(("127.0.0.1", port))
            s.sendall(f"POST /api/v1/deorbit HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\n"
                      f"Content-Length: {len(body)}\r\n\r\n".encode() + body)
            socks.append(s)
        counts["deorbit"] += 42
        stop.wait(10)
        for s in socks:
            s.close()


def attack_keys(url, stop, counts):
    body = json.dumps({f"{i:x}": 0 for i in range(90_000)}, separators=(",", ":")).encode()
    with httpx.Client(base_url=url, timeout=120) as http:
        while not stop.is_set():
            http.post("/api/v1/sizing", content=body, headers={"content-type": "application/json"})
            counts["keys"] += 1


def attack_study(url, stop, counts):
    body = big_study(10_000)
    with httpx.Client(base_url=url, timeout=300) as http:
        while not stop.is_set():
            r = http.post("/api/v1/studies", json=body)
            counts["study"] += 1
            if r.status_code == 202:
                http.delete(f"/api/v1/studies/{r.json()['id']}", params={"purge": "true"})


def _viewer(url):
    import viser
    from websockets.sync.client import connect

    with httpx.Client(base_url=url, timeout=30) as http:
        port = http.post("/live/sessions", json={}).json()["viewer_port"]
    return lambda session: connect(f"ws://127.0.0.1:{port}/session/{session}", subprotocols=[f"viser-v{viser.__version__}"],
                                   open_timeout=30, max_size=None)


def attack_viewer_big(url, stop, counts):
    opener = _viewer(url)
    payload = b"\0" * (49 << 20)

    def one(i):
        while not stop.is_set():
            try:
                with opener(f"tab-big{i:05d}") as ws:
                    ws.send(payload)
                    while True:
                        ws.recv(timeout=30)
            except Exception:  # noqa: BLE001 - closed by the guard: expected
                counts["viewer_big"] += 1

    threads = [threading.Thread(target=one, args=(i,), daemon=True) for i in range(4)]
    for t in threads:
        t.start()
    stop.wait()


def attack_viewer_many(url, stop, counts):
    opener = _viewer(url)
    held = []
    for i in range(1000):
        if stop.is_set():
            break
        try:
            held.append(opener(f"tab-many{i:05d}"))
            counts["viewer_many"] += 1
        except Exception:  # noqa: BLE001
            pass
    stop.wait()
    for ws in held:
        ws.close()


def attack_half_sent(url, stop, counts):
    port = _port(url)
    while not stop.is_set():
        socks = []
        for _ in range(3000):
            try:
                s = socket.create_connection(("127.0.0.1", port))
                s.sendall(f"POST /api/v1/sizing HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n".encode())
                socks.append(s)
            except OSError:
                break
        counts["half_sent"] += len(socks)
        stop.wait(15)
        for s in socks:
            s.close()


def attack_refines(url, stop, counts):
    with httpx.Client(base_url=url, timeout=300) as http:
        session = http.post("/live/sessions", json={}).json()["session_id"]

    def one(days):
        with httpx.Client(base_url=url, timeout=300) as c:
            while not stop.is_set():
                r = c.post(f"/live/sessions/{session}/refine", json={"seq": 1, "scenario": slow_scenario(days), "parts": ["deorbit"]})
                counts["refines"] += 1
                what = "budget" if r.status_code == 200 and "budget" in str(r.json().get("errors")) else r.status_code
                counts[f"refines {what}"] = counts.get(f"refines {what}", 0) + 1

    threads = [threading.Thread(target=one, args=(d,), daemon=True) for d in (59.0, 60.0)]
    for t in threads:
        t.start()
    stop.wait()


def _tally(counts: dict, key: str) -> None:
    counts[key] = counts.get(key, 0) + 1


def _tally_5xx(counts: dict, name: str, responses) -> None:
    """Count the 5xx answers of ``responses`` as ``counts[name + " 5xx"]``, and each one's status and
    error type (``name 5xx 500 storage_error``), so that a run says what failed."""
    bad = [r for r in responses if r.status_code >= 500]
    counts[f"{name} 5xx"] = counts.get(f"{name} 5xx", 0) + len(bad)
    for r in bad:
        try:
            kind = r.json()["detail"][0].get("type", "")
        except (ValueError, KeyError, IndexError, TypeError, AttributeError):
            kind = r.text[:60]
        _tally(counts, f"{name} 5xx {r.status_code} {kind}")


def _crowd(n: int, one, stop) -> None:
    """``one()`` in ``n`` threads at once, until ``stop``."""
    for _ in range(n):
        threading.Thread(target=one, daemon=True).start()
    stop.wait()


def _flood_scenario(seq: int) -> dict:
    from idsice_core.mission.scenario import baseline_scenario

    d = baseline_scenario().to_json_dict()
    d["spacecraft"].update(sail_count=16, sail_scale=1.0 + (seq % 100_000) * 1e-6)
    d["attitude"].update(series_points=5000, lqr={**d["attitude"]["lqr"], "horizon": "finite"})
    return d


def attack_update_flood(url, stop, counts):
    with httpx.Client(base_url=url, timeout=60) as http:
        session = http.post("/live/sessions", json={}).json()["session_id"]
    seq = iter(range(1, 10**9))
    lock = threading.Lock()

    def one():
        with httpx.Client(base_url=url, timeout=120) as c:
            while not stop.is_set():
                with lock:
                    n = next(seq)
                try:
                    r = c.post(f"/live/sessions/{session}/update", json={"seq": n, "scenario": _flood_scenario(n)})
                    what = "stale" if r.status_code == 200 and r.json().get("stale") else r.status_code
                except httpx.HTTPError:
                    what = "transport"
                _tally(counts, f"update_flood {what}")

    _crowd(100, one, stop)


def _finished_study(http, cases: int = 4000) -> str:
    job = http.post("/api/v1/studies", json={"axes": [{"path": "orbit.perigee_alt_km", "range": {"start": 300, "stop": 700, "num": cases}}],
                                           "outputs": ["sizing.total_mass_kg", "sizing.sail_area_m2"]}).json()["id"]
    while http.get(f"/api/v1/studies/{job}").json()["state"] in ("queued", "running"):
        time.sleep(0.5)
    return job


def attack_downloads(url, stop, counts):
    with httpx.Client(base_url=url, timeout=120) as http:
        job = _finished_study(http)

    def one():
        with httpx.Client(base_url=url, timeout=120) as c:
            while not stop.is_set():
                try:
                    r = c.get(f"/api/v1/studies/{job}/results", params={"format": "csv"})
                    what = r.status_code
                except httpx.HTTPError:
                    what = "transport"
                _tally(counts, f"downloads {what}")

    _crowd(100, one, stop)


def attack_store_fill(url, stop, counts):
    from idsice_core.mission.scenario import baseline_scenario

    base = baseline_scenario().to_json_dict()
    names = iter(range(10**9))
    lock = threading.Lock()

    def one():
        with httpx.Client(base_url=url, timeout=60) as c:
            while not stop.is_set():
                with lock:
                    n = next(names)
                body = {**base, "name": f"fill {n:09d}", "description": "x" * 5000}  # ~7 kB, each new
                r = c.post("/api/v1/scenarios", json=body)
                _tally(counts, f"store_fill {r.status_code}")

    _crowd(4, one, stop)


RACE_STUDY = {"axes": [{"path": "orbit.perigee_alt_km", "range": {"start": 300.0, "stop": 700.0, "num": 2000}}],
              "outputs": ["deorbit.reentry_s"], "base": {"deorbit": {"max_days": 2.0}}}


def attack_resume_race(url, stop, counts):
    import random

    draw = random.Random(28)
    with httpx.Client(base_url=url, timeout=120) as http:
        while not stop.is_set():
            job = http.post("/api/v1/studies", json=RACE_STUDY).json()["id"]
            counts["resume_race"] += 1
            stop.wait(draw.uniform(0.5, 1.3))
            http.delete(f"/api/v1/studies/{job}")
            with ThreadPoolExecutor(2) as both:
                answers = list(both.map(lambda _: http.post(f"/api/v1/studies/{job}/resume"), range(2)))
            _tally_5xx(counts, "resume_race", answers)
            deadline, status = time.monotonic() + 120, {}
            while not stop.is_set() and time.monotonic() < deadline:
                status = http.get(f"/api/v1/studies/{job}").json()
                if status["state"] not in ("queued", "running"):
                    break
                stop.wait(0.5)
            if status.get("state") == "done":
                rows = len(http.get(f"/api/v1/studies/{job}/results", params={"limit": 2000}).json()["rows"])
                key = "resume_race done" if rows == status["n_cases"] == status["n_done"] else "resume_race LOST CHUNK"
                _tally(counts, key)
            http.delete(f"/api/v1/studies/{job}", params={"purge": "true"})


def attack_purge_race(url, stop, counts):
    with httpx.Client(base_url=url, timeout=120) as http:
        while not stop.is_set():
            job = http.post("/api/v1/studies", json=RACE_STUDY).json()["id"]
            stop.wait(0.3)
            calls = [lambda: http.delete(f"/api/v1/studies/{job}", params={"purge": "true"}),
                     lambda: http.post(f"/api/v1/studies/{job}/resume"), lambda: http.post(f"/api/v1/studies/{job}/resume")]
            with ThreadPoolExecutor(3) as all_of_them:
                answers = list(all_of_them.map(lambda call: call(), calls))
            _tally_5xx(counts, "purge_race", answers)
            http.delete(f"/api/v1/studies/{job}", params={"purge": "true"})
            counts["purge_race"] += 1


def attack_cross_site(url, stop, counts):
    with httpx.Client(base_url=url, timeout=120) as http:
        scenario_id = http.post("/api/v1/scenarios", json={"name": "a public constant"}).json()["id"]
        while not stop.is_set():
            r = http.get(f"/api/v1/scenarios/{scenario_id}/report", headers={"Sec-Fetch-Site": "cross-site", "Sec-Fetch-Dest": "image"})
            _tally(counts, f"cross_site {r.status_code}")
            stop.wait(0.05)


ATTACKS = {"deorbit": attack_deorbit, "keys": attack_keys, "study": attack_study, "viewer_big": attack_viewer_big,
           "viewer_many": attack_viewer_many, "half_sent": attack_half_sent, "refines": attack_refines,
           "update_flood": attack_update_flood, "downloads": attack_downloads, "store_fill": attack_store_fill,
           "resume_race": attack_resume_race, "purge_race": attack_purge_race, "cross_site": attack_cross_site}
