"""``GET /scenario-schema`` and ``GET /limits``: what a scenario may contain."""

from __future__ import annotations

from fastapi import APIRouter

from idsice_core.scenario import LIMITS, scenario_json_schema

router = APIRouter(tags=["schema"])


@router.get("/scenario-schema")
def scenario_schema() -> dict:
    """JSON Schema (draft 2020-12) of a scenario file, ``idsice-scenario/1``."""
    return scenario_json_schema()


@router.get("/limits")
def limits() -> dict[str, float]:
    """Work limits of one evaluation; a scenario past them gets a 422 naming the limit."""
    return dict(LIMITS)
