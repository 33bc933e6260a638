"""The compliance Monte Carlo's cases run on the study backends: a process pool gives the rows of
this process for the same chunks."""

from __future__ import annotations

import pytest

from app.batch.backends import InProcessBackend, ProcessPoolBackend
from idsice_core.mission.compliance import evaluate_compliance
from idsice_core.mission.scenario import load_scenario

pytestmark = pytest.mark.slow

SCENARIO = {"compliance": {"samples": 16, "seed": 3, "p_tumble": 0.3},
            "orbit": {"perigee_alt_km": 400.0, "apogee_alt_km": 420.0}, "deorbit": {"cd": None, "area_m2": None}}


def test_a_process_pool_and_this_process_give_the_same_numbers():
    scenario = load_scenario(SCENARIO)
    with InProcessBackend() as here:
        local = evaluate_compliance(scenario, map_chunks=here.map_chunks, chunks=2).to_json_dict()
    with ProcessPoolBackend(2) as pool:
        pooled = evaluate_compliance(scenario, map_chunks=pool.map_chunks, chunks=2).to_json_dict()
    assert pooled == local
    one_chunk = evaluate_compliance(scenario).to_json_dict()
    for a, b in zip(one_chunk["lifetimes_days"], local["lifetimes_days"]):
        assert a == pytest.approx(b, rel=1e-8)
    assert one_chunk["p_5y"] == local["p_5y"] and one_chunk["rules"] == local["rules"]
