"""Evaluation: the whole scenario (``POST /evaluate``) or one part of it.

Each handler is a plain ``def`` (FastAPI runs it in its thread pool) calling one core function.
"""

from __future__ import annotations

from concurrent.futures.process import BrokenProcessPool
from typing import Annotated, Literal

from fastapi import APIRouter, Query

from idsice_core import evaluate as core
from idsice_core.scenario import Scenario

from .deps import ExecutorDep
from .models import NOT_JSON, AttitudeOut, DeorbitOut, EvaluationOut, LifetimeOut, SizingOut, error_responses

router = APIRouter(tags=["evaluation"])

_ERRORS = error_responses({422: "invalid scenario, work limit exceeded or numerical failure", **NOT_JSON})
Part = Literal["sizing", "attitude", "deorbit", "lifetime"]


@router.post("/evaluate", response_model=EvaluationOut, response_model_exclude_unset=True, responses=_ERRORS)
def evaluate(
    scenario: Scenario,
    executor: ExecutorDep,
    parts: Annotated[list[Part] | None, Query(description="parts to compute (repeat the parameter); default all")] = None,
) -> dict:
    """Evaluate a scenario: sizing, attitude, de-orbit and lifetime (or the ``parts`` asked for)."""
    try:
        return core.evaluate(scenario, parts=parts or core.PARTS, executor=executor)
    except BrokenProcessPool:  # a worker died (e.g. killed): answer from this process instead
        return core.evaluate(scenario, parts=parts or core.PARTS)


@router.post("/sizing", response_model=SizingOut, responses=_ERRORS)
def sizing(scenario: Scenario) -> dict:
    """Mass, inertia, sail area, Cd, maximum torque and the frame check."""
    return core.evaluate_sizing(scenario)


@router.post("/attitude", response_model=AttitudeOut, responses=_ERRORS)
def attitude(scenario: Scenario) -> dict:
    """Closed-loop attitude control: settle times, peak torque, energy and the series."""
    return core.evaluate_attitude(scenario)


@router.post("/deorbit", response_model=DeorbitOut, responses=_ERRORS)
def deorbit(scenario: Scenario) -> dict:
    """De-orbit: re-entry time, its solar-activity spread and the series."""
    return core.evaluate_deorbit(scenario)


@router.post("/lifetime", response_model=LifetimeOut, responses=_ERRORS)
def lifetime(scenario: Scenario) -> dict:
    """Orbital lifetime and the 25-year / 5-year compliance."""
    return core.evaluate_lifetime(scenario)
