"""The batch engine against single evaluation (idsice_core.mission.evaluate), case by case.

Acceptance: re-entry time within 0.5 % of single evaluation, every other output within
1e-9 relative where no integrator is involved; a case that fails is a row with its reason.
"""

from __future__ import annotations

import math

import pytest

from idsice_core.mission.batch import (
    BATCH_SETTINGS_OVERRIDES,
    Case,
    batch_integrator_settings,
    evaluate_case,
    evaluate_cases,
    run_chunk,
)
from idsice_core.mission.study import OUTPUTS, STUDY_LIMITS, generate_cases, load_study

SIZING = [o for o in OUTPUTS if o.startswith("sizing.") and not o.startswith("sizing.max_torque_Nm.")]


def run_both(study_dict):
    study = load_study(study_dict)
    table = generate_cases(study)
    cases = [Case(i, u) for i, u in enumerate(table.updates(range(study.n_cases)))]
    return study, evaluate_cases(study, cases), [evaluate_case(study, c) for c in cases]


def rel(a: float, b: float) -> float:
    return abs(a - b) / max(abs(b), 1e-300)


def test_batched_sizing_equals_single_evaluation_to_1e_9():
    # every sizing output, in studies of at most STUDY_LIMITS["outputs_max"] outputs each
    most = STUDY_LIMITS["outputs_max"]
    for outputs in (SIZING[k:k + most] for k in range(0, len(SIZING), most)):
        study, batch, single = run_both({
            "axes": [{"path": "environment.f107", "values": [70.0, 250.0]},
                     {"path": "environment.atmosphere", "values": ["nrlmsis2.1", "exponential"]}],
            "base": {"spacecraft": {"sail_length_m": 6.0}, "attitude": {"altitude_km": 450.0}, "frame": {"load_altitude_km": 250.0}},
            "outputs": outputs,
        })
        assert len(batch) == 4
        for b, s in zip(batch, single):
            assert b["status"] == s["status"] == "ok"
            for name in outputs:
                if isinstance(s[name], float):
                    assert rel(b[name], s[name]) <= 1e-9, (name, b[name], s[name])
                else:
                    assert b[name] == s[name], name
        if "sizing.total_mass_kg" in outputs:
            # and the closed forms: m1 + 2n m2 + n m3 + m4 = 1.33 + 8 * 0.0125 + 4 * 0.01065 * 12 + 0.57; n l w
            for row in batch:
                assert row["sizing.total_mass_kg"] == pytest.approx(2.0 + 4 * 1420 * 7.5e-6 * 12.0, rel=1e-14)
                assert row["sizing.sail_area_m2"] == pytest.approx(4 * 6.0 * 2.0, rel=1e-15)
                assert 2.0 < row["sizing.cd_face_on"] < 2.6  # Eq. (28) near 2.2 in LEO (Fig. 8)


def test_numerical_torque_maximum_is_evaluated_per_case():
    study, batch, single = run_both({"axes": [{"path": "environment.f107", "values": [200.0]}],
                                     "outputs": ["sizing.max_torque_Nm.2", "sizing.max_yaw_torque_eq38_Nm"]})
    for b, s in zip(batch, single):
        assert b == s
        # Eq. (38) is the yaw maximum of the loads model within a few per cent
        assert b["sizing.max_torque_Nm.2"] == pytest.approx(b["sizing.max_yaw_torque_eq38_Nm"], rel=0.05)


def test_batched_deorbit_agrees_with_single_evaluation_within_half_a_percent():
    study, batch, single = run_both({
        "axes": [{"path": "deorbit.mass_kg", "distribution": {"kind": "uniform", "low": 1.6, "high": 2.4}},
                 {"path": "deorbit.area_m2", "distribution": {"kind": "uniform", "low": 50.0, "high": 78.0}},
                 {"path": "orbit.perigee_alt_km", "distribution": {"kind": "uniform", "low": 310.0, "high": 350.0}},
                 {"path": "environment.f107", "distribution": {"kind": "uniform", "low": 70.0, "high": 250.0}}],
        "design": {"kind": "lhs", "samples": 8, "seed": 11},
        "outputs": ["deorbit.reentry_s", "deorbit.reentered", "deorbit.mass_kg", "deorbit.area_m2", "deorbit.cd",
                    "deorbit.spread_reentry_s.f107_70", "deorbit.spread_reentry_s.f107_250"],
    })
    for b, s in zip(batch, single):
        assert b["status"] == s["status"] == "ok"
        assert b["deorbit.reentered"] is s["deorbit.reentered"] is True
        assert 3600.0 < s["deorbit.reentry_s"] < 24 * 3600.0  # hours-long, as Table 3
        assert rel(b["deorbit.reentry_s"], s["deorbit.reentry_s"]) < 5e-3
        for spread in ("deorbit.spread_reentry_s.f107_70", "deorbit.spread_reentry_s.f107_250"):
            assert rel(b[spread], s[spread]) < 5e-3
        for name in ("deorbit.mass_kg", "deorbit.area_m2", "deorbit.cd"):
            assert b[name] == s[name]
        assert b["deorbit.mass_kg"] == b["deorbit.mass_kg"] and b["deorbit.cd"] == 2.2
    # more area per mass, lower perigee, higher F10.7: each shortens the re-entry
    worst = max(batch, key=lambda r: r["deorbit.reentry_s"])
    best = min(batch, key=lambda r: r["deorbit.reentry_s"])
    assert worst["environment.f107"] < best["environment.f107"] or worst["orbit.perigee_alt_km"] > best["orbit.perigee_alt_km"]


def test_modes_from_the_free_molecular_model_and_no_reentry():
    drag = ["deorbit.cd_area_m2", "deorbit.sail_projected_area_m2", "deorbit.attitude_assumption"]
    study, batch, single = run_both({
        "axes": [{"path": "deorbit.mode", "values": ["DO", "CS", "TUMBLE"]}],
        "base": {"deorbit": {"cd": None, "area_m2": None, "max_days": 0.5},
                 "attitude": {"failed_elements": [{"sail": 1, "element": 2, "stuck_deg": 90.0}]}},
        "outputs": ["deorbit.reentry_s", "deorbit.reentered", "deorbit.cd", "deorbit.area_m2", *drag],
    })
    do, cs, tumble = batch
    for b, s in zip(batch, single):  # the same builder fills both
        assert [b[n] for n in drag] == [s[n] for n in drag]
    assert do["deorbit.sail_projected_area_m2"] == pytest.approx(48.0 + 16.0 * 2.0 / math.pi, rel=1e-12)
    assert do["deorbit.attitude_assumption"].startswith("DO: every sail face-on, with 1 element stuck: sail 1 element 2 at 90 deg")
    # tumbling: about half the drag area of DO, a longer re-entry, and the stuck element does not matter
    assert 0.45 < tumble["deorbit.cd_area_m2"] / do["deorbit.cd_area_m2"] < 0.6
    assert tumble["deorbit.sail_projected_area_m2"] == pytest.approx(32.0, rel=1e-12)
    assert tumble["deorbit.reentered"] is True and tumble["deorbit.reentry_s"] > 1.5 * do["deorbit.reentry_s"]
    assert rel(tumble["deorbit.reentry_s"], single[2]["deorbit.reentry_s"]) < 5e-3
    assert do["deorbit.reentered"] is True and rel(do["deorbit.reentry_s"], single[0]["deorbit.reentry_s"]) < 5e-3
    assert do["deorbit.area_m2"] == pytest.approx(64.01, rel=1e-12)  # n l w + a^2
    # the stowed 1U does not come down within half a day: a result, not a failure
    assert cs["status"] == "ok" and cs["deorbit.reentered"] is False and cs["deorbit.reentry_s"] is None
    assert cs["deorbit.area_m2"] == pytest.approx(0.01, rel=1e-12)
    for b, s in zip(batch, single):
        assert b["deorbit.cd"] == pytest.approx(s["deorbit.cd"], rel=1e-9)
        assert b["deorbit.reentered"] == s["deorbit.reentered"]


def test_failed_cases_are_rows_with_their_reason_and_the_study_goes_on():
    # Cd A / m = 10 x 1e4 / 1e-6 = 1e11 m^2/kg (every value inside the scenario bounds): a drag
    # deceleration of ~1e7 m/s^2 that no integration step resolves. With 1000 kg the same
    # sail has Cd A / m = 100 m^2/kg, near Table 3's 70.
    study, batch, single = run_both({
        "axes": [{"path": "deorbit.mass_kg", "values": [1000.0, 1e-6]},
                 {"path": "orbit.perigee_alt_km", "values": [330.0, 700.0]}],
        "base": {"deorbit": {"area_m2": 1e4, "cd": 10.0}},
        "outputs": ["deorbit.reentry_s", "deorbit.mass_kg"],
    })
    assert [r["status"] for r in batch] == ["ok", "failed", "failed", "failed"]
    numerical = batch[2]
    assert numerical["error"].startswith("deorbit: ") and "step" in numerical["error"]
    assert numerical["deorbit.reentry_s"] is None and numerical["deorbit.mass_kg"] is None
    invalid = batch[1]
    assert invalid["error"] == "invalid scenario: orbit.apogee_alt_km: apogee_alt_km (685) must not be below perigee_alt_km (700)"
    for b, s in zip(batch, single):
        assert b["status"] == s["status"] and b["error"] == s["error"]
    ok, ref = batch[0], single[0]
    assert 3600.0 < ok["deorbit.reentry_s"] < 24 * 3600.0
    assert rel(ok["deorbit.reentry_s"], ref["deorbit.reentry_s"]) < 5e-3
    assert ok["deorbit.mass_kg"] == ref["deorbit.mass_kg"] == 1000.0


def test_run_chunk_takes_the_study_or_its_json_and_keeps_the_order():
    study = load_study({"axes": [{"path": "spacecraft.sail_width_m", "values": [1.0, 2.0, 3.0]}],
                        "outputs": ["sizing.sail_area_m2"]})
    table = generate_cases(study)
    cases = [(i, table.case_values(i)) for i in (2, 0)]
    rows = run_chunk(study.canonical_json(), cases)
    assert rows == run_chunk(study, cases)
    assert [r["case"] for r in rows] == [2, 0]
    assert [r["sizing.sail_area_m2"] for r in rows] == [4 * 8.0 * 3.0, 4 * 8.0 * 1.0]
    assert all(math.isfinite(r["sizing.sail_area_m2"]) for r in rows)


def test_batch_integrator_settings_are_the_documented_ones():
    settings = batch_integrator_settings()
    for name, value in BATCH_SETTINGS_OVERRIDES.items():
        assert getattr(settings, name) == value, name
