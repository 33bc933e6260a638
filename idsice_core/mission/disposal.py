"""The disposal probability, live: the compliance Monte Carlo's samples in slices, an estimate after each.

The dashboard's disposal card shows P(re-entry within 5 and 25 years), their 95 % intervals, the
90 % lifetime interval (P5 / P50 / P95) with its re-entry dates and window, and the P90 lifetime
while the samples are still being flown. Its engine is the compliance
part's (:mod:`idsice_core.mission.compliance`), not a second one:

- the same samples: :func:`~idsice_core.mission.compliance.monte_carlo_draws` from PCG64(
  ``compliance.seed``), whose first n samples are those of a draw of n (the uniforms are drawn
  row by row); the failure rows only decide each row's mode (their envelope is not drawn on:
  :func:`~idsice_core.mission.failure_table.failure_rows` with ``envelope=False``, the same modes);
- the same lifetimes: each slice of samples through the batch engine, as the compliance part
  runs them (a sample's lifetime does not depend on the company of its batch);
- the same statistics: :func:`~idsice_core.mission.compliance.statistics` and
  :func:`~idsice_core.mission.disposal_interval.prediction_interval` over the samples so far.

So the estimate after n samples is the compliance part's numbers for ``compliance.samples`` = n
at the same seed, and the last (``final``) is ``POST /api/v1/compliance``'s (tests). The slices
(:func:`slices`): FIRST_SLICE samples first (a first estimate within a second of a change on
the baseline), then each slice as large as all before it; the first flies as two halves at once
(:func:`pieces`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterator

from .compliance import COMPLIANCE_PART, monte_carlo_draws, sample_lifetimes, statistics
from .disposal_interval import prediction_interval, starts_ns
from .evaluate_builders import build
from .evaluate_inputs import _numerics
from .failure_table import failure_rows
from .parts import PartSpec
from .results_disposal import DisposalEstimateResults
from .scenario import Scenario

#: Samples of the first estimate.
FIRST_SLICE = 100


@dataclass(frozen=True)
class DisposalPlan:
    """The samples of a scenario's Monte Carlo: each one's attitude case, scenario updates and start
    (ns since 1970 UTC), in draw order; ``from_tle``: they start from ``orbit.tle``'s epoch."""

    cases: tuple[str, ...]
    updates: tuple[dict[str, Any], ...]
    starts_ns: tuple[int, ...]
    from_tle: bool

    @property
    def samples(self) -> int:
        return len(self.cases)


def disposal_plan(scenario: Scenario) -> DisposalPlan:
    """The compliance part's samples of ``scenario`` (the module docstring)."""
    with _numerics("compliance"):
        _, _, draws = monte_carlo_draws(scenario, failure_rows(scenario, envelope=False))
        return DisposalPlan(tuple(draws.cases), tuple(draws.updates), tuple(starts_ns(draws.updates)), scenario.orbit.tle is not None)


def slices(samples: int, first: int = FIRST_SLICE) -> list[tuple[int, int]]:
    """(start, stop) of each slice of ``samples``: ``first``, then doubling what is done."""
    out, start = [], 0
    size = max(1, min(first, samples))
    while start < samples:
        stop = min(samples, start + size)
        out.append((start, stop))
        start, size = stop, stop
    return out


def pieces(samples: int, first: int = FIRST_SLICE) -> list[tuple[int, int, bool]]:
    """The :func:`slices` as work for two workers: (start, stop, an estimate after it). The first
    slice is cut in two halves that fly at once, so that the first estimate (after both) comes in
    about half the time; each later slice is one piece."""
    out: list[tuple[int, int, bool]] = []
    for k, (start, stop) in enumerate(slices(samples, first)):
        middle = (start + stop) // 2
        if k == 0 and start < middle < stop:
            out.append((start, middle, False))
            start = middle
        out.append((start, stop, True))
    return out


def slice_lifetimes(scenario: Scenario, plan: DisposalPlan, start: int, stop: int) -> tuple[list, list]:
    """The lifetimes (days, None beyond the horizon) and statuses of samples ``start`` to ``stop``."""
    with _numerics("compliance"):
        return sample_lifetimes(scenario, list(plan.updates[start:stop]), None, 1)


def estimate(scenario: Scenario, plan: DisposalPlan, days: list, ok: list) -> DisposalEstimateResults:
    """The estimate from the first ``len(days)`` samples (the compliance part's statistics of them)."""
    n = len(days)
    with _numerics("compliance"):
        stats = statistics(days, ok, list(plan.cases[:n]), scenario)
        return build(DisposalEstimateResults, "disposal", {
            "samples": n, "target_samples": plan.samples, "final": n == plan.samples, "seed": stats["seed"],
            "failed_samples": stats["failed_samples"], "p_5y": stats["p_5y"], "p_5y_ci95": stats["p_5y_ci95"],
            "p_25y": stats["p_25y"], "p_25y_ci95": stats["p_25y_ci95"], "p50_days": stats["p50_days"], "p90_days": stats["p90_days"],
            **prediction_interval(days, ok, list(plan.starts_ns[:n]), from_tle=plan.from_tle),
        })


def progressive(scenario: Scenario) -> Iterator[DisposalEstimateResults]:
    """Every estimate of ``scenario``, slice after slice, in this process (the last is final)."""
    plan = disposal_plan(scenario)
    days: list = []
    ok: list = []
    for start, stop in slices(plan.samples):
        got_days, got_ok = slice_lifetimes(scenario, plan, start, stop)
        days += got_days
        ok += got_ok
        yield estimate(scenario, plan, days, ok)


def evaluate_disposal(scenario: Scenario) -> DisposalEstimateResults:
    """The final estimate: every sample, in one batch (the numbers of the compliance part)."""
    plan = disposal_plan(scenario)
    days, ok = slice_lifetimes(scenario, plan, 0, plan.samples)
    return estimate(scenario, plan, days, ok)


#: The live disposal card (:class:`~idsice_core.mission.parts.PartSpec`): streamed to the dashboard,
#: estimate after estimate; cached by the compliance part's inputs, within its CPU budget.
DISPOSAL_PART = PartSpec(
    "disposal", evaluate_disposal, DisposalEstimateResults, COMPLIANCE_PART.inputs,
    "The disposal probability, live: P(re-entry within 5 and 25 years), their 95 % intervals, the 90 % lifetime\n"
    "interval (P5 / P50 / P95) with its re-entry dates and window, and the P90 lifetime, from the compliance\n"
    "Monte Carlo's first samples on.",
    live="stream", cost=5, cost_field="compliance.samples", budget_setting="compliance_cpu_budget_s")
