"""Disposal compliance over REST: the Monte Carlo, the report and the ephemeris of a stored scenario.

- ``POST /compliance``: a scenario in, the ``compliance`` part out (the Monte Carlo and the
  failure table; seconds per thousand samples, bounded by ``compliance_samples_max`` and
  ``compliance_sample_years_max``).
- ``GET /scenarios/{id}/report``: the self-contained HTML report of a stored scenario
  (:mod:`app.report`; everything computed now, in the request's thread).
- ``GET /scenarios/{id}/ephemeris?format=oem|czml|csv``: its de-orbit trajectory as a CCSDS
  OEM 2.0 (KVN, TEME, UTC), CZML (Cesium, FIXED frame) or CSV (TEME, SI).
"""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Query, Response

from app.http import refuse_server_files
from idsice_core.mission.compliance import evaluate_compliance
from idsice_core.mission.ephemeris import FORMATS, ephemeris_text
from idsice_core.mission.results import ComplianceMonteCarloResults
from idsice_core.mission.scenario import Scenario

from .deps import StoreDep
from .models import NOT_JSON, error_responses
from .scenarios import ScenarioId, _load

router = APIRouter(tags=["compliance"])

_ERRORS = error_responses({422: "invalid scenario, work limit exceeded or numerical failure", **NOT_JSON})
_ID_ERRORS = {**error_responses({422: "invalid stored scenario or numerical failure; loc names the field",
                                 404: "no scenario with that id"})}
_SUFFIX = {"oem": "oem", "czml": "czml", "csv": "csv"}


@router.post("/compliance", response_model=ComplianceMonteCarloResults, responses=_ERRORS)
def compliance(scenario: Scenario) -> ComplianceMonteCarloResults:
    """Probabilistic disposal compliance: P(re-entry within 5 and 25 years) with 95 % intervals, the
    verdict per rule, and the failure table (``compliance`` section of the scenario)."""
    refuse_server_files(scenario)
    return evaluate_compliance(scenario)


@router.get("/scenarios/{scenario_id}/report", response_class=Response, responses={
    **_ID_ERRORS, 200: {"content": {"text/html": {"schema": {"type": "string"}}}, "description": "the report, one HTML file"}})
def get_report(scenario_id: ScenarioId, store: StoreDep) -> Response:
    """The disposal report of a stored scenario: one self-contained HTML page (prints to A4 and Letter)."""
    from app.report import build_report

    scenario = _load(store, scenario_id)
    refuse_server_files(scenario, loc=("scenario",))
    return Response(build_report(scenario), media_type="text/html; charset=utf-8",
                    headers={"Content-Disposition": f'inline; filename="idsice-report-{scenario_id[:12]}.html"'})


@router.get("/scenarios/{scenario_id}/ephemeris", response_class=Response, responses={
    **_ID_ERRORS, 200: {"content": {m: {"schema": {"type": "string"}} for m in sorted(set(FORMATS.values()))},
                        "description": "the de-orbit trajectory"}})
def get_ephemeris(
    scenario_id: ScenarioId,
    store: StoreDep,
    format: Annotated[Literal["oem", "czml", "csv"], Query(description="oem: CCSDS OEM 2.0 KVN (TEME, UTC); czml: Cesium (FIXED); "
                                                                         "csv: TEME, SI")] = "oem",
) -> Response:
    """The de-orbit trajectory of a stored scenario as an ephemeris file."""
    scenario = _load(store, scenario_id)
    refuse_server_files(scenario, loc=("scenario",))
    return Response(ephemeris_text(scenario, format), media_type=FORMATS[format],
                    headers={"Content-Disposition": f'attachment; filename="idsice-{scenario_id[:12]}.{_SUFFIX[format]}"'})
