"""Size to rule (static/design.js) in real headless Chromium against the real server: the design job runs
on the server, the trade curve is drawn from its answer, and "Apply this size" moves the sliders, the
cards and the 3D view to the sized design.

The scenario: two sails on an 80 kg host at 750 km, the exponential atmosphere, 12 samples, the
5-year rule at 0.6 (its answer lies within the sail-scale slider's 0.25-4). The references are the
core's: the sizing (:func:`design_to_rule`) and the sizing part of the sized scenario; the host's pinned
80 kg carried to the new scale (shown pinned), and the disposal card's estimate the sizing's P at the design.
"""

from __future__ import annotations

import json

import pytest

from idsice_core.mission.design import DesignRequest, design_to_rule
from idsice_core.mission.parts import evaluate_sizing
from idsice_core.mission.scenario import load_scenario
from tests.app.design_cases import SCENARIO

from .conftest import sail_fraction

pytestmark = pytest.mark.browser

WAIT_MS = 240_000  # the waits' limit on a shared machine (a condition, not a timing)
HOST = {**SCENARIO, "name": "size to rule", "spacecraft": {**SCENARIO["spacecraft"], "sail_scale": 1.0},
        "deorbit": {**SCENARIO["deorbit"], "mass_kg": 80.0, "max_days": 1.0}, "attitude": {"duration_s": 600}}
REQUEST = DesignRequest(rule="5y", probability=0.6)


@pytest.fixture(scope="module")
def reference():
    return design_to_rule(load_scenario(HOST), REQUEST)


def test_a_sized_design_applied_moves_the_sliders_the_cards_and_the_3d_view(new_browser, open_dashboard, tmp_path, reference):
    assert 0.25 < reference.sail_scale < 1.0
    path = tmp_path / "host.json"
    path.write_text(json.dumps(HOST))
    dash = open_dashboard(new_browser())
    page = dash.page
    page.set_default_timeout(WAIT_MS)
    page.set_input_files("#file-upload", str(path))
    page.wait_for_function("() => window.idsice.state().scenario.deorbit.mass_kg === 80")
    page.select_option("#ctl-mode", "DO")  # the sails face-on: their size shows
    dash.wait_settled(WAIT_MS)
    dash.wait_viewer()
    before = dash.stable_viewer_pixels()

    page.select_option("#size-rule-rule", "5y")
    page.fill("#size-rule-probability", "0.6")
    page.click("[data-testid=btn-size]")
    page.wait_for_function("() => ['done', 'failed', 'refused'].includes(document.querySelector('#size-rule').dataset.designState)",
                           timeout=WAIT_MS)
    panel = page.locator("#size-rule")
    assert panel.get_attribute("data-design-state") == "done", page.locator("#size-status").inner_text()
    shown = float(panel.get_attribute("data-design-scale"))
    assert shown == pytest.approx(reference.sail_scale, rel=1e-6)  # the server's answer: the core's
    assert "the rule binds" in page.locator("[data-testid=size-reason]").inner_text()
    assert panel.get_attribute("data-design-for") == "current"
    # the trade curve: the core's probabilities at each scale, and a drawn chart
    series = json.loads(page.locator("#size-curve").get_attribute("data-series"))
    curve = [p for p in reference.curve if not p.bus_alone]
    assert series[0] == pytest.approx([p.sail_scale for p in curve], rel=1e-6)
    assert series[1] == pytest.approx([p.p_5y for p in curve]) and series[4] == pytest.approx([p.p_25y for p in curve])
    assert page.locator("#size-curve canvas").count() >= 1
    assert page.locator("#size-table tbody tr.design").count() == 1

    area_before = dash.metric("sail_area")
    page.click("[data-testid=btn-apply-size]")
    dash.wait_settled(WAIT_MS)
    dash.wait_refined(WAIT_MS)
    state = page.evaluate("window.idsice.state()")["scenario"]
    assert state["spacecraft"]["sail_scale"] == reference.sail_scale and state["frame"]["gas_moles"] == reference.gas_moles
    # the pinned host mass carried to the new scale (the smaller sail's film taken off), and shown as pinned
    flown = reference.scenario["deorbit"]["mass_kg"]
    # (the design's total mass is its affine mass model at the answer: the same value to rounding)
    assert state["deorbit"]["mass_kg"] == flown == pytest.approx(reference.total_mass_kg, rel=1e-12) and flown < 80.0
    ballistic = dash.wait_for_metric("ballistic", not_equal="", timeout_ms=WAIT_MS)
    assert "(pinned)" in ballistic and float(ballistic.split()[0]) == pytest.approx(flown, rel=1e-3)
    # the sliders and their number boxes follow
    assert float(page.locator("#ctl-sail_scale").input_value()) == pytest.approx(reference.sail_scale, abs=0.005)  # its step: 0.01
    assert float(page.locator("#num-sail_scale").input_value()) == pytest.approx(reference.sail_scale, rel=1e-3)
    # the cards: the sizing part of the sized scenario
    sized = evaluate_sizing(load_scenario(reference.scenario))
    area = dash.wait_for_metric("sail_area", not_equal=area_before, timeout_ms=WAIT_MS)
    assert float(area.split()[0]) == pytest.approx(sized.sail_area_m2, rel=2e-3)
    total = float(dash.metric("total_mass").split()[0])
    assert total == pytest.approx(sized.total_mass_kg, rel=2e-3)
    assert page.locator("#size-rule").get_attribute("data-design-for") == "applied"
    # the disposal card: the compliance's own estimate of the sized scenario, the sizing's P at the design
    page.wait_for_function("() => document.body.dataset.disposalSeq === String(window.idsice.scenarioSeq())"
                           " && document.body.dataset.disposalFinal === '1'", timeout=WAIT_MS)
    assert dash.metric("disposal_p5").startswith(f"{100 * reference.p_rule:.1f} % [{100 * reference.p_rule_ci95[0]:.1f}, ")
    # the 3D view: the sails shrank with the scale (1 -> the answer)
    after = dash.stable_viewer_pixels()
    assert sail_fraction(after) < 0.9 * sail_fraction(before)
