"""Attitude-control timings: the 1 Hz closed loop over 3000 s with allocation, and the linear
LQR response over 3000 s (min of repeats; the machine is shared).

Run: python bench/bench_attitude.py
"""

from __future__ import annotations

import time

from idsice_core.models import attitude as at


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    case = at.table1_case()  # one NRLMSIS call, outside the timings
    at.simulate_attitude(case)  # warm caches (quadrature, assembly matrix)

    closed = best_of(lambda: at.simulate_attitude(case), 9)
    result = at.simulate_attitude(case)
    steps = result.series.t_s.size - 1
    evaluations = result.allocation_iterations * steps + 1

    linear = best_of(
        lambda: at.linear_response(case.inertia_kgm2, case.orbital_rate_rad_s, case.initial_euler_rad, case.initial_rates_rad_s, duration_s=3000.0),
        50,
    )
    finite = best_of(
        lambda: at.linear_response(case.inertia_kgm2, case.orbital_rate_rad_s, case.initial_euler_rad, case.initial_rates_rad_s, duration_s=3000.0, horizon="finite"),
        5,
    )
    print(f"closed loop, 3000 s at 1 Hz with allocation (Table 1): {closed * 1e3:.1f} ms  (target <= 150 ms)")
    print(f"  loads evaluations: {evaluations:.0f} ({result.allocation_iterations:.4f} per period)")
    print(f"  per control period (observation, LQR, allocation, loads, rigid body; the whole run over {steps}): {closed / steps * 1e6:.1f} us")
    print(f"linear LQR response, 3000 s on a 1 s grid, infinite horizon: {linear * 1e3:.2f} ms  (target <= 5 ms)")
    print(f"linear LQR response, finite horizon (Eq. 33 integrated): {finite * 1e3:.1f} ms")
    print(f"settling: linear {result.linear_settle_s} s, closed loop {result.settle_s} s; torque error {result.torque_error_rel:.2e}")


if __name__ == "__main__":
    main()
