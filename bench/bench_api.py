"""Server time of the REST API on the paper's baseline (target: POST /evaluate <= 300 ms).

Runs the real FastAPI application in-process through TestClient (no network) and reads the
``Server-Timing`` header, the time from the request entering the application to the
response's start (validation, evaluation, serialisation). Also times the core's ``evaluate``
alone, per part, and the cheap endpoints. Prints the minimum and the median over repeats:
the machine is shared, so the minimum is the figure to compare.

Usage: python bench/bench_api.py [--repeats N]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as `idsice serve` does (app/cli.py), before numpy loads

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from fastapi.testclient import TestClient  # noqa: E402

from app.api import create_api_app  # noqa: E402
from app.settings import Settings  # noqa: E402
from idsice_core import evaluate as core  # noqa: E402
from idsice_core.scenario import baseline_scenario  # noqa: E402


def server_ms(response) -> float:
    header = response.headers["server-timing"]
    return float(header.split("dur=")[1])


def summarise(label: str, values_ms: list[float], target_ms: float | None = None) -> None:
    best, median = min(values_ms), statistics.median(values_ms)
    verdict = "" if target_ms is None else ("  (target <= %g ms: %s)" % (target_ms, "met" if best <= target_ms else "NOT met"))
    print(f"{label:<44} min {best:8.1f} ms   median {median:8.1f} ms   n={len(values_ms)}{verdict}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()

    scenario = baseline_scenario()
    body = scenario.to_json_dict()
    with tempfile.TemporaryDirectory() as store, TestClient(create_api_app(Settings(store_dir=store))) as client:
        warm = client.post("/api/v1/evaluate", json=body)  # first call: imports, NRLMSIS start-up
        assert warm.status_code == 200, warm.text
        print(f"first POST /evaluate (cold): {server_ms(warm):.1f} ms; response {len(warm.content) / 1024:.0f} KiB")

        endpoints = [("POST /api/v1/evaluate", "post", "/api/v1/evaluate", 300.0)]
        endpoints += [(f"POST /api/v1/{p}", "post", f"/api/v1/{p}", None) for p in core.PARTS]
        endpoints += [("GET /api/v1/health", "get", "/api/v1/health", None),
                      ("GET /api/v1/scenarios/baseline", "get", "/api/v1/scenarios/baseline", None),
                      ("POST /api/v1/evaluate, invalid (422)", "post422", "/api/v1/evaluate", None)]
        for label, method, path, target in endpoints:
            times, wall = [], []
            for _ in range(args.repeats):
                start = time.perf_counter()
                if method == "get":
                    response = client.get(path)
                elif method == "post422":
                    response = client.post(path, json={"attitude": {"duration_s": 1e9}})
                else:
                    response = client.post(path, json=body)
                wall.append((time.perf_counter() - start) * 1e3)
                assert response.status_code == (422 if method == "post422" else 200), response.text
                times.append(server_ms(response))
            summarise(f"{label} server time", times, target)
            if target is not None:
                summarise(f"{label} client round trip (in-process)", wall)

    print()
    parts: dict[str, list[float]] = {p: [] for p in core.PARTS}
    totals = []
    for _ in range(args.repeats):
        start = time.perf_counter()
        core.evaluate(scenario, progress=lambda part, i, n, dt: dt is not None and parts[part].append(dt * 1e3))
        totals.append((time.perf_counter() - start) * 1e3)
    summarise("core evaluate(baseline), all parts", totals)
    for part, values in parts.items():
        summarise(f"  {part}", values)
    return 0


if __name__ == "__main__":
    sys.exit(main())
