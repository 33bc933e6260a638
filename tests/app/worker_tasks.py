"""Task functions for tests/app/test_workers.py, importable by the worker processes (not a test module)."""

import time


def spin(seconds: float) -> float:
    """Burn CPU for ``seconds`` of wall time; returns the count of loops."""
    end, n = time.monotonic() + seconds, 0
    while time.monotonic() < end:
        n += 1
    return float(n)


def spin_cpu(seconds: float) -> float:
    """Burn ``seconds`` of this process's CPU time (however long that takes on a busy machine)."""
    end, n = time.process_time() + seconds, 0
    while time.process_time() < end:
        n += 1
    return float(n)
