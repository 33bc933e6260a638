"""Imported once by the worker pools' forkserver (:mod:`app.compute.workers`): the core's modules and
two cheap evaluations (NRLMSIS, the numba kernels), so that every worker forked from it starts
warm, in milliseconds, instead of paying ~3 s on its first task."""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import idsice_core.mission.disposal  # noqa: E402, F401
import idsice_core.mission.evaluate  # noqa: E402, F401
import idsice_core.models.attitude  # noqa: E402, F401
import idsice_core.models.lifetime  # noqa: E402, F401
import idsice_core.models.orbit  # noqa: E402, F401


def warm_up() -> None:
    """The baseline's sizing, a 10 s attitude run, its orbit parts and four samples of its disposal
    Monte Carlo: loads NRLMSIS and every numba kernel of the live parts (compiled here on a fresh
    install, ~20 s once, and read from numba's cache after: ~1 s). A worker forked after it pays
    none of that on its first task, within its CPU budget; the refine workers are replaced after
    every long task (a disposal slice), and each replacement used to reload ~0.3 s of kernels for
    its next orbit group or disposal plan."""
    from idsice_core.mission.disposal import disposal_plan, slice_lifetimes
    from idsice_core.mission.parts import evaluate_attitude, evaluate_sizing
    from idsice_core.mission.scenario import baseline_scenario
    from idsice_core.mission.shared_orbit import ORBIT_PARTS, evaluate_orbit_parts

    scenario = baseline_scenario()
    evaluate_sizing(scenario)
    evaluate_attitude(scenario.model_copy(update={"attitude": scenario.attitude.model_copy(update={"duration_s": 10.0})}))
    evaluate_orbit_parts(scenario, ORBIT_PARTS)
    few = scenario.model_copy(update={"compliance": scenario.compliance.model_copy(update={"samples": 4})})
    slice_lifetimes(few, disposal_plan(few), 0, 4)


if os.environ.get("IDSICE_NO_WARM_UP") != "1":
    try:
        warm_up()
    except Exception:  # noqa: BLE001 - a worker that starts cold still works
        pass
