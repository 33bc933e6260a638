"""The server's two pools of worker processes: the evaluation pool of the REST API
(:func:`evaluate_pool`) and the dashboard's refine workers (:class:`RefineWorker`), each a
:class:`~app.compute.workers.WorkerPool`, and the entry points their workers run."""

from __future__ import annotations

import os
import threading
from concurrent.futures import Future

from app.compute.workers import WorkerPool

#: Nice levels below the server of the refine workers (the slider's fast path gets the CPU
#: first) and of the evaluation workers of the REST API (below the refines: a program's
#: many slow REST requests give way to the dashboard's; at +5, 42 slow de-orbits in flight
#: took the live /update p95 to x4.5, at +10 x2.4). The study workers run at +15.
REFINE_NICE = 10
EVALUATE_NICE = 12
#: The live /update's parts (sizing, the linear response, Fig. 8) run in processes of their own at
#: this nice level: above the refines, below the server. In the server's threads they held its
#: interpreter lock: a flood of one session's 16-sail, finite-horizon updates (~180 ms of Python
#: each, computed back to back) kept the honest /health waiting (issue 28).
UPDATE_NICE = 3
#: Update worker processes: one per core, at most two; one key holds at most one of them.
UPDATE_WORKERS = max(1, min(2, os.cpu_count() or 1))
#: Refine worker processes: one per core, at most two; a tab may hold all of them (its parts in parallel).
REFINE_WORKERS = max(1, min(2, os.cpu_count() or 1))
#: Evaluation workers unless IDSICE_EVALUATE_WORKERS says otherwise: one per core, at most three.
DEFAULT_EVALUATE_WORKERS = min(3, os.cpu_count() or 1)


def compute_part(part: str, scenario_json: dict):
    """Worker entry: the part's results for a scenario (as JSON, validated again here)."""
    from idsice_core.mission.evaluate import evaluate_part
    from idsice_core.mission.scenario import Scenario

    return evaluate_part(part, Scenario.model_validate(scenario_json))


def evaluate_part_of(part: str, scenario):
    """Worker entry: the part's results for a (pickled) scenario."""
    from idsice_core.mission.evaluate import evaluate_part

    return evaluate_part(part, scenario)


def evaluate_batch_of(parts: list[str], scenario) -> dict:
    """Worker entry: the results of parts that share their work (a group, ``evaluate.part_batches``),
    each equal to its part's, or the exception its part raises."""
    from idsice_core.mission.evaluate import evaluate_batch

    return evaluate_batch(parts, scenario)


def disposal_plan_of(scenario):
    """Worker entry: the compliance Monte Carlo's samples of the disposal card."""
    from idsice_core.mission.disposal import disposal_plan

    return disposal_plan(scenario)


def disposal_slice_of(scenario, plan, start: int, stop: int):
    """Worker entry: the lifetimes and statuses of samples ``start`` to ``stop`` of ``plan``."""
    from idsice_core.mission.disposal import slice_lifetimes

    return slice_lifetimes(scenario, plan, start, stop)


class RefineWorker:
    """The dashboard's slow parts (closed loop, de-orbit, lifetime, Fig. 14, the track) and the
    disposal card's samples: a :class:`WorkerPool` of REFINE_WORKERS processes at REFINE_NICE,
    round robin across sessions (a session's parts may take every worker: they run in
    parallel), each part within ``budget_s`` CPU seconds and each of the disposal card's tasks
    within ``compliance_budget_s``. Its second pool, of UPDATE_WORKERS processes at UPDATE_NICE,
    computes the live /update's parts (:meth:`run_update`), one worker at most per key.
    """

    def __init__(self, budget_s: float | None = None, workers: int = REFINE_WORKERS, compliance_budget_s: float | None = None) -> None:
        self.budget_s = budget_s
        self.compliance_budget_s = compliance_budget_s
        self.pool = WorkerPool("refine", workers, nice=REFINE_NICE, per_key=workers)
        self.update_pool = WorkerPool("update", UPDATE_WORKERS, nice=UPDATE_NICE, per_key=1)

    def start(self) -> None:
        """Start the workers now (the forkserver's imports take ~1 s) instead of at the first change."""
        self.update_pool.run("warm-up", os.getpid)
        self.pool.run("warm-up", os.getpid)

    def run_update(self, session: str, part: str, scenario) -> object:
        """The update part's results for ``session``'s tab (or its access key), computed in an update
        worker within ``budget_s``; the part's error is raised here."""
        return self.update_pool.submit(session, evaluate_part_of, part, scenario, budget_s=self.budget_s, label=part).result()

    def submit(self, session: str, part: str, scenario) -> Future:
        """The part's results (a core result model) for ``session``'s tab, as a Future."""
        return self.pool.submit(session, evaluate_part_of, part, scenario, budget_s=self.budget_s, label=part)

    def submit_batch(self, session: str, parts: list[str], scenario) -> Future:
        """The results of ``parts`` computed together (``evaluate.evaluate_batch``): a Future of {part: result or exception}."""
        return self.pool.submit(session, evaluate_batch_of, list(parts), scenario, budget_s=self.budget_s, label=parts[0])

    def submit_disposal(self, session: str, fn, *args) -> Future:
        """One of the disposal card's tasks (:func:`disposal_plan_of`, :func:`disposal_slice_of`) for ``session``'s tab."""
        return self.pool.submit(f"{session}:disposal", fn, *args, budget_s=self.compliance_budget_s, label="disposal",
                                budget_setting="compliance_cpu_budget_s")

    def run(self, part: str, scenario, session: str = "") -> object:
        return self.submit(session, part, scenario).result()

    def close(self) -> None:
        self.pool.close()
        self.update_pool.close()


_POOL_LOCK = threading.Lock()


def evaluate_pool(app) -> WorkerPool | None:
    """The application's evaluation pool (created at its first use), or None when
    ``evaluate_workers`` is 0 (evaluations then run in the request's thread, without budget)."""
    pool = getattr(app.state, "evaluate_pool", None)
    if pool is not None:
        return pool
    workers = app.state.settings.evaluate_workers
    workers = DEFAULT_EVALUATE_WORKERS if workers is None else workers
    if workers == 0:
        return None
    with _POOL_LOCK:
        pool = getattr(app.state, "evaluate_pool", None)
        if pool is None:
            # one fairness key (an access key, a live tab, or all anonymous clients together) holds at
            # most `workers` of the pool's 2 x workers places: another key's quick task always finds one
            pool = app.state.evaluate_pool = WorkerPool("evaluate", workers, nice=EVALUATE_NICE, per_key=workers)
    return pool
