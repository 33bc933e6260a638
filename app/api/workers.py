"""Worker processes that evaluate a scenario's parts side by side (``IDSICE_EVALUATE_WORKERS``).

The four parts of ``POST /evaluate`` are independent and CPU-bound in Python, so threads do not
overlap them (the GIL); processes do. The pool uses the ``forkserver`` start method with the
core preloaded, so a worker starts in milliseconds and never inherits the server's threads
(uvicorn, viser). The numbers are the same as in-process: the same functions run on the same
pickled scenario.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import Executor, ProcessPoolExecutor

_PRELOAD = ["idsice_core.evaluate", "idsice_core.attitude", "idsice_core.orbit", "idsice_core.lifetime"]


def _warm_up() -> int:
    """Run in each new worker: one cheap evaluation, so NRLMSIS and the imports are ready."""
    from idsice_core.evaluate import evaluate_sizing
    from idsice_core.scenario import baseline_scenario

    evaluate_sizing(baseline_scenario())
    return os.getpid()


def create_executor(workers: int) -> Executor:
    """A process pool of ``workers`` processes (one BLAS thread each), warming up in the background."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before the forkserver imports numpy
    try:
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(_PRELOAD)
    except ValueError:  # no forkserver on this platform
        context = multiprocessing.get_context("spawn")
    executor = ProcessPoolExecutor(max_workers=workers, mp_context=context)
    for _ in range(workers):
        executor.submit(_warm_up)  # not awaited: the first requests may still wait for it
    return executor
