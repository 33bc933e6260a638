"""Imported once by the worker pools' forkserver (:mod:`app.compute.workers`): the core's modules and
two cheap evaluations (NRLMSIS, the numba kernels), so that every worker forked from it starts
warm, in milliseconds, instead of paying ~3 s on its first task."""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import idsice_core.mission.evaluate  # noqa: E402, F401
import idsice_core.models.attitude  # noqa: E402, F401
import idsice_core.models.lifetime  # noqa: E402, F401
import idsice_core.models.orbit  # noqa: E402, F401


def warm_up() -> None:
    """One baseline sizing and a 10 s attitude run: loads NRLMSIS and the numba kernels (the
    closed loop's are compiled here on a fresh install, ~10 s once, and read from numba's cache
    after), so that no worker's first task pays for them within its CPU budget."""
    from idsice_core.mission.parts import evaluate_attitude, evaluate_sizing
    from idsice_core.mission.scenario import baseline_scenario

    scenario = baseline_scenario()
    evaluate_sizing(scenario)
    evaluate_attitude(scenario.model_copy(update={"attitude": scenario.attitude.model_copy(update={"duration_s": 10.0})}))


if os.environ.get("IDSICE_NO_WARM_UP") != "1":
    try:
        warm_up()
    except Exception:  # noqa: BLE001 - a worker that starts cold still works
        pass
