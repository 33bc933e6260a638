"""A real ``idsice serve`` killed with SIGKILL and started again finds every scenario and study.

The server (``python -m app.cli serve``, the code of ``idsice serve``) runs on free loopback
ports with its own temporary IDSICE_STORE_DIR and IDSICE_STUDIES_DIR. The test stores
scenarios, runs a small study to the end and leaves a larger one running, then SIGKILLs
the server's process group (the server and its worker processes: what a crash or an
OOM kill does) in the middle of that study. A new server on the same ports must:

- answer every stored scenario by id with the very JSON it answered before the kill;
- list both studies, the finished one with the same status and rows as before;
- show the killed study as ``interrupted`` with the rows of the chunks it had finished,
  resume it without redoing those chunks, and end with the rows of an uninterrupted run
  of the same study (computed here, in this process);
- leave no temporary file of the killed server behind once its directories were opened.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from app.batch import InProcessBackend, StudyJob, default_chunk_size
from idsice_core.mission.study import load_study
from tests.app.crash_writer import random_scenario
from tests.browser.harness import free_port, wait_http

REPO = Path(__file__).resolve().parents[2]
N_SCENARIOS = 12
SMALL = {"name": "restart: small", "axes": [{"path": "spacecraft.sail_scale", "range": {"start": 0.5, "stop": 2.0, "num": 16}}],
         "outputs": ["sizing.total_mass_kg", "sizing.sail_area_m2", "sizing.frame.min_moles"]}
#: ~1 ms per case (NRLMSIS for Cd at each F10.7), 4 chunks of 500: killed after its first chunks.
LARGE = {"name": "restart: running", "axes": [{"path": "environment.f107", "range": {"start": 70, "stop": 250, "num": 25}},
                                              {"path": "frame.gas_moles", "range": {"start": 1, "stop": 20, "num": 80}}],
         "outputs": ["sizing.total_mass_kg", "sizing.cd_face_on", "sizing.frame.min_moles"]}
DESCRIBED = ("id", "name", "state", "n_cases", "n_done", "n_failed", "progress", "created_unix", "finished_unix", "columns", "axes", "outputs")


class Server:
    """``python -m app.cli serve`` in its own process group, on fixed ports and directories."""

    def __init__(self, port: int, viewer_port: int, env: dict, log: Path) -> None:
        self.url = f"http://127.0.0.1:{port}"
        self.log = open(log, "ab")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "app.cli", "serve", "--host", "127.0.0.1", "--port", str(port), "--viewer-port", str(viewer_port)],
            cwd=REPO, env=env, stdout=self.log, stderr=subprocess.STDOUT, start_new_session=True)
        wait_http(self.url + "/api/v1/health", self.proc, timeout_s=90)
        self.http = httpx.Client(base_url=self.url, timeout=30)

    def kill(self) -> int:
        """SIGKILL the server and its workers (its process group); returns the server's pid."""
        self.http.close()
        os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait(timeout=10)
        self.log.close()
        return self.proc.pid

    def stop(self) -> None:
        self.http.close()
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self.log.close()


def _wait(get, predicate, timeout_s: float = 90.0):
    deadline = time.monotonic() + timeout_s
    while True:
        value = get()
        if predicate(value) or time.monotonic() > deadline:
            return value
        time.sleep(0.05)


def _rows(http: httpx.Client, job_id: str) -> list:
    body = http.get(f"/api/v1/studies/{job_id}/results", params={"limit": 100_000}).json()
    return body["rows"]


@pytest.mark.slow
def test_a_killed_server_restarts_with_every_scenario_and_study(tmp_path):
    store_dir, studies_dir = tmp_path / "scenarios", tmp_path / "studies"
    env = {**os.environ, "IDSICE_STORE_DIR": str(store_dir), "IDSICE_STUDIES_DIR": str(studies_dir),
           "IDSICE_STUDY_WORKERS": "1", "IDSICE_EVALUATE_WORKERS": "0", "PYTHONUNBUFFERED": "1", "PYTHONPATH": str(REPO)}
    port, viewer_port = free_port(), free_port()
    log = tmp_path / "server.log"
    timings = {}
    begin = time.perf_counter()
    server = Server(port, viewer_port, env, log)
    timings["first start"] = time.perf_counter() - begin
    try:
        http = server.http
        rng = random.Random(8)
        posted = {}
        for _ in range(N_SCENARIOS):
            scenario = random_scenario(rng)
            r = http.post("/api/v1/scenarios", json=scenario.to_json_dict())
            assert r.status_code == 201, r.text
            posted[r.json()["id"]] = scenario
        assert set(posted) == {s.content_id() for s in posted.values()}
        before = {sid: http.get(f"/api/v1/scenarios/{sid}").json() for sid in posted}

        small = http.post("/api/v1/studies", json=SMALL).json()
        small_status = _wait(lambda: http.get(f"/api/v1/studies/{small['id']}").json(), lambda s: s["state"] == "done")
        assert small_status["state"] == "done" and small_status["n_done"] == 16
        small_rows = _rows(http, small["id"])
        large = http.post("/api/v1/studies", json=LARGE).json()
        url = f"/api/v1/studies/{large['id']}"
        running = _wait(lambda: http.get(url).json(), lambda s: s["n_done"] > 0 or s["state"] not in ("queued", "running"))
        assert running["state"] == "running" and 0 < running["n_done"] < running["n_cases"] == 2000, running

        dead_pid = server.kill()  # in the middle of the large study
        timings["up before the kill"] = time.perf_counter() - begin
    except BaseException:
        server.stop()
        raise
    chunks = studies_dir / large["id"] / "chunks"
    kept = {p.name: p.stat().st_mtime_ns for p in chunks.glob("c*.json")}
    chunk_size = default_chunk_size(load_study(LARGE))
    assert chunk_size == 500 and kept and len(kept) < 2000 // chunk_size
    # What a kill inside a write leaves behind (the server's tag: its pid, now dead).
    tag = f"p{dead_pid}s1"
    leftovers = [store_dir / f".tmp-{next(iter(posted))}.json-{tag}-crash123", chunks / f".tmp-c0000003.json-{tag}-crash456"]
    for path in leftovers:
        path.write_bytes(b'{"rows": [{"case": 35')

    begin = time.perf_counter()
    server = Server(port, viewer_port, env, log)  # the same ports and directories
    timings["restart"] = time.perf_counter() - begin
    try:
        http = server.http
        for sid in posted:
            r = http.get(f"/api/v1/scenarios/{sid}")
            assert r.status_code == 200 and r.json() == before[sid] == posted[sid].to_json_dict()
        assert sorted(p.stem for p in store_dir.glob("*.json")) == sorted(posted)

        listed = {s["id"]: s for s in http.get("/api/v1/studies").json()}
        assert set(listed) == {small["id"], large["id"]}
        after_small = http.get(f"/api/v1/studies/{small['id']}").json()
        assert {k: after_small[k] for k in DESCRIBED} == {k: small_status[k] for k in DESCRIBED}
        assert _rows(http, small["id"]) == small_rows

        status = http.get(url).json()
        assert status["state"] == "interrupted" and "server stopped" in status["error"]
        assert listed[large["id"]]["state"] == "interrupted"
        assert status["n_done"] == chunk_size * len(kept) >= running["n_done"]
        partial = _rows(http, large["id"])
        assert [row[0] for row in partial] == list(range(status["n_done"]))
        assert not any(p.exists() for p in leftovers) and not list(tmp_path.rglob(".tmp-*"))  # swept at open

        assert http.post(f"{url}/resume").status_code == 202
        done = _wait(lambda: http.get(url).json(), lambda s: s["state"] not in ("queued", "running"))
        assert done["state"] == "done" and done["n_done"] == 2000 and done["n_failed"] == 0
        resumed_rows = _rows(http, large["id"])
        timings["resume"] = time.perf_counter() - begin - timings["restart"]
        assert {p.name: p.stat().st_mtime_ns for p in chunks.glob("c*.json") if p.name in kept} == kept  # not redone
    finally:
        stopping = time.perf_counter()
        server.stop()
        timings["stop"] = time.perf_counter() - stopping

    reference = StudyJob(tmp_path / "reference", load_study(LARGE))
    reference.run(InProcessBackend())
    columns = reference.study.columns()
    assert resumed_rows[:len(partial)] == partial
    assert resumed_rows == [[row[c] for c in columns] for row in reference.rows()]
    print(f"\nrestart: {N_SCENARIOS} scenarios and 2 studies found after SIGKILL; killed at {running['n_done']}/2000 cases "
          f"({len(kept)} chunks kept); " + ", ".join(f"{k} {v:.1f} s" for k, v in timings.items()))
    assert json.loads((studies_dir / large["id"] / "status.json").read_text())["state"] == "done"
