"""The Table 3 de-orbit in IDSICE and in Basilisk, alternating in one run: the time ratio.

The case (the paper's Table 3): 2 kg, Cd 2.2, 64 m^2, 330 x 685 km, i = 9 deg, RAAN, argument
of perigee and true anomaly 0, from 2019-01-01T00:00Z, F10.7 = F10.7a = 150 sfu, Ap = 4, down to
100 km. The physics of each, side by side:

==========================  ==========================================  ===========================================
                            IDSICE (``propagate_deorbit``)              Basilisk (``bsk`` 2.12)
==========================  ==========================================  ===========================================
gravity                     two-body + J2 (``include_j2``)              two-body + J2 (``useSphericalHarmonicsGravityModel``, degree 2)
atmosphere                  NRLMSIS 2.1 (pymsis), geodetic altitude     NRLMSISE-00 (``msisAtmosphere``), spherical altitude
air                         co-rotating with the Earth                  at rest in inertial space (cannonball ``dragDynamicEffector``)
drag                        cannonball, Cd A / m = 70.4 m^2/kg          cannonball, the same Cd, A and m
integrator                  Gauss-Legendre collocation, 12 nodes,       RK4, fixed 2 s steps
                            half-revolution steps, adaptive
stop                        the 100 km crossing, interpolated           the first 2 s step below 100 km
==========================  ==========================================  ===========================================

Each repeat runs IDSICE, then Basilisk, then IDSICE..., each timed warm (its imports and first
run done before), so both see the same load; the ratio is the median of Basilisk's times over
the median of IDSICE's, in wall time and in CPU time (``time.process_time``: on a shared machine
Basilisk's quarter-second runs are preempted more often than IDSICE's milliseconds, and the wall
ratio moved from 15x to 31x between two runs of the same code; the CPU ratio is the steady one). Also printed: where IDSICE's time goes in one de-orbit (NRLMSIS calls
and points, steps, the rest), and both re-entry times.

Basilisk is an optional dependency (``pip install .[peer]``, the ``bsk`` package), never needed
by the tests. Run: ``python bench/bench_peer.py [--repeats 5]``.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as the server and the CLI
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from idsice_core.constants import MU_EARTH, R_EARTH  # noqa: E402
from idsice_core.models import orbit  # noqa: E402

PERIGEE_M, APOGEE_M, INCLINATION_DEG = 330e3, 685e3, 9.0
MASS_KG, CD, AREA_M2 = 2.0, 2.2, 64.0
END_ALT_M = 100e3
STEP_S = 2.0
F107, AP = 150.0, 4.0


def idsice_deorbit() -> float:
    """Re-entry time of the Table 3 case by IDSICE, s."""
    return orbit.propagate_deorbit(orbit.paper_table3_case()).reentry_s


def _j2_model():
    """Basilisk's spherical-harmonics gravity of degree 2 with IDSICE's J2 (no support-data file: none is downloaded)."""
    from Basilisk.simulation.sphericalHarmonicsGravityModel import SphericalHarmonicsGravityModel

    from idsice_core.constants import J2_EARTH

    model = SphericalHarmonicsGravityModel()
    model.muBody, model.radEquator, model.maxDeg = MU_EARTH, R_EARTH, 2
    model.cBar = [[1.0], [0.0, 0.0], [-J2_EARTH / math.sqrt(5.0), 0.0, 0.0]]  # fully normalised C20
    model.sBar = [[0.0], [0.0, 0.0], [0.0, 0.0, 0.0]]
    return model


class BasiliskDeorbit:
    """The Table 3 case in Basilisk: spacecraft, Earth with J2, MSIS atmosphere, cannonball drag, RK4 at 2 s."""

    def __init__(self) -> None:
        from Basilisk.architecture import messaging
        from Basilisk.simulation import dragDynamicEffector, msisAtmosphere, spacecraft
        from Basilisk.utilities import SimulationBaseClass, macros, orbitalMotion, simIncludeGravBody

        self.messaging, self.macros = messaging, macros
        sim = SimulationBaseClass.SimBaseClass()
        process = sim.CreateNewProcess("deorbit")
        process.addTask(sim.CreateNewTask("dynamics", macros.sec2nano(STEP_S)))
        sat = spacecraft.Spacecraft()
        sat.ModelTag = "sail"
        sat.hub.mHub = MASS_KG
        gravity = simIncludeGravBody.gravBodyFactory()
        earth = gravity.createEarth()
        earth.isCentralBody = True
        earth.gravityModel = _j2_model()
        gravity.addBodiesTo(sat)
        atmosphere = msisAtmosphere.MsisAtmosphere()
        atmosphere.ModelTag = "msis"
        atmosphere.planetRadius = R_EARTH
        atmosphere.addSpacecraftToModel(sat.scStateOutMsg)
        self._weather = []
        for k in range(23):  # 21 three-hourly and daily Ap slots, then F10.7 (1944-slot mean) and F10.7 of the day before
            payload = messaging.SwDataMsgPayload()
            payload.dataValue = AP if k < 21 else F107
            self._weather.append(messaging.SwDataMsg().write(payload))
            atmosphere.swDataInMsgs[k].subscribeTo(self._weather[-1])
        drag = dragDynamicEffector.DragDynamicEffector()
        drag.ModelTag = "drag"
        drag.coreParams.projectedArea = AREA_M2
        drag.coreParams.dragCoeff = CD
        drag.coreParams.comOffset = [0.0, 0.0, 0.0]
        drag.atmoDensInMsg.subscribeTo(atmosphere.envOutMsgs[0])
        sat.addDynamicEffector(drag)
        sim.AddModelToTask("dynamics", sat)
        sim.AddModelToTask("dynamics", atmosphere)
        sim.AddModelToTask("dynamics", drag)
        elements = orbitalMotion.ClassicElements()
        elements.a = R_EARTH + 0.5 * (PERIGEE_M + APOGEE_M)
        elements.e = (APOGEE_M - PERIGEE_M) / (2.0 * R_EARTH + PERIGEE_M + APOGEE_M)
        elements.i = math.radians(INCLINATION_DEG)
        elements.Omega = elements.omega = elements.f = 0.0
        self.r0, self.v0 = orbitalMotion.elem2rv(MU_EARTH, elements)
        self.sim, self.sat = sim, sat

    def run(self, limit_s: float = 2.0 * 86400.0, chunk_s: float = 120.0) -> float:
        """Re-entry time, s: the simulation advanced ``chunk_s`` at a time until below END_ALT_M (to the 2 s step)."""
        self.sat.hub.r_CN_NInit = self.r0
        self.sat.hub.v_CN_NInit = self.v0
        self.sim.InitializeSimulation()
        recorder = self.sat.scStateOutMsg.recorder()
        self.sim.AddModelToTask("dynamics", recorder)
        t = 0.0
        while t < limit_s:
            t += chunk_s
            self.sim.ConfigureStopTime(self.macros.sec2nano(t))
            self.sim.ExecuteSimulation()
            r = np.asarray(recorder.r_BN_N)
            below = np.flatnonzero(np.linalg.norm(r, axis=1) - R_EARTH < END_ALT_M)
            if below.size:
                return float(recorder.times()[below[0]]) * 1e-9
        return math.nan


def idsice_profile() -> str:
    """Where one IDSICE de-orbit's time goes: NRLMSIS calls and points (pymsis, as the propagator calls it), steps, the rest."""
    from idsice_core.models import atmosphere_kernels

    calls, points, msis_s = [0], [0], [0.0]
    original = atmosphere_kernels.run_table  # every NRLMSIS call of the propagator (pymsis's Fortran routine)

    def counted(table, *args, **kwargs):
        start = time.perf_counter()
        out = original(table, *args, **kwargs)
        msis_s[0] += time.perf_counter() - start
        calls[0] += 1
        points[0] += int(table.shape[1])
        return out

    idsice_deorbit()  # warm again after Basilisk's run
    atmosphere_kernels.run_table = counted
    try:
        start = time.perf_counter()
        result = orbit.propagate_deorbit(orbit.paper_table3_case())
        total = time.perf_counter() - start
    finally:
        atmosphere_kernels.run_table = original
    return (f"IDSICE, one de-orbit: {1e3 * total:.1f} ms, {result.n_steps} steps; NRLMSIS {calls[0]} calls, {points[0]} points, "
            f"{1e3 * msis_s[0]:.1f} ms ({100 * msis_s[0] / total:.0f} %); the rest (collocation, Python) {1e3 * (total - msis_s[0]):.1f} ms")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    try:
        peer = BasiliskDeorbit()
    except ImportError as exc:
        print(f"Basilisk is not installed ({exc}): pip install .[peer]")
        return 2
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    ours, theirs = idsice_deorbit(), peer.run()  # warm: imports, caches, the first run
    times: dict[str, list[float]] = {"idsice": [], "basilisk": []}
    cpu: dict[str, list[float]] = {"idsice": [], "basilisk": []}
    for _ in range(args.repeats):
        for name, run in (("idsice", idsice_deorbit), ("basilisk", peer.run)):
            start, start_cpu = time.perf_counter(), time.process_time()
            run()
            times[name].append(time.perf_counter() - start)
            cpu[name].append(time.process_time() - start_cpu)
    median = {name: statistics.median(v) for name, v in times.items()}
    median_cpu = {name: statistics.median(v) for name, v in cpu.items()}
    print(f"re-entry: IDSICE {ours / 3600:.3f} h, Basilisk {theirs / 3600:.3f} h")
    for name, v in times.items():
        print(f"{name:9s} median {1e3 * median[name]:8.1f} ms   min {1e3 * min(v):8.1f} ms   CPU median {1e3 * median_cpu[name]:8.1f} ms"
              f"   ({args.repeats} warm runs, alternating)")
    print(f"ratio (Basilisk / IDSICE, medians): {median['basilisk'] / median['idsice']:.1f}x wall, "
          f"{median_cpu['basilisk'] / median_cpu['idsice']:.1f}x CPU")
    print(idsice_profile())
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
