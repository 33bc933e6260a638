"""Task functions for tests/app/test_workers.py, importable by the worker processes (not a test module)."""

import time


def spin(seconds: float) -> float:
    """Burn CPU for ``seconds`` of wall time; returns the count of loops."""
    end, n = time.monotonic() + seconds, 0
    while time.monotonic() < end:
        n += 1
    return float(n)
