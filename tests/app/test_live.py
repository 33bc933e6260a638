"""The live routes' refine worker process (app.live.RefineWorker) ends with its server.

A real ``idsice serve`` subprocess, stopped as a user stops it; psutil watches its children.
"""

from __future__ import annotations

import signal
import time

import psutil
import pytest

from app.live import REFINE_NICE
from bench.bench_load import running_server


def _refine_worker(server_pid: int, timeout_s: float = 90.0) -> psutil.Process:
    """The server's niced spawn child (started at launch by the warm-up thread)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for child in psutil.Process(server_pid).children():
            try:
                if "spawn_main" in " ".join(child.cmdline()) and child.nice() == REFINE_NICE:
                    return child
            except psutil.Error:
                pass
        time.sleep(0.2)
    raise AssertionError("no refine worker appeared")


@pytest.mark.slow
def test_stopping_the_server_ends_its_refine_worker_and_leaves_no_process_behind():
    with running_server() as server:
        worker = _refine_worker(server.process.pid)
        children = psutil.Process(server.process.pid).children(recursive=True)
        assert worker in children
        server.process.send_signal(signal.SIGTERM)  # as `kill` or a service manager stops it
        server.process.wait(timeout=30)
        # uvicorn re-raises SIGTERM after its shutdown, so no exit handler runs: the worker
        # must notice by itself that its parent is gone
        _, alive = psutil.wait_procs(children, timeout=20)
        assert [p.pid for p in alive] == []
