"""What you see is true (issue 27): verdicts, the headline above the fold, freshness, the
share link, attitude honesty and the viewer's panel, in real Chromium against the real server.

Each test fails on the dashboard before issue 27 and passes after it. They share one browser
(module scope) and the session's server, and each takes a few seconds.
"""

from __future__ import annotations

import pytest

from .conftest import VIEWPORT
from .harness import fresh_chromium

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def ctx(playwright_driver):
    with fresh_chromium(playwright_driver, VIEWPORT) as context:
        yield context


@pytest.fixture()
def dash(ctx, open_dashboard):
    d = open_dashboard(ctx)
    yield d
    d.page.close()


# --- finding 2: one verdict per card, no green sub-check under a failure, an empty tube never passes ----
def test_one_verdict_per_card_and_no_green_sub_check_under_a_failure(dash):
    page = dash.page
    badges = page.eval_on_selector_all("#card-sizing .badge", "els => els.map((e) => e.closest('h3') !== null)")
    assert badges == [True]  # one verdict, in the card's title: shown first
    assert dash.page.locator("[data-testid=frame-status]").inner_text() == "PASS"
    for moles, verdict, sub in ((5.0, "burst at the hot case", "met alone; the frame fails"), (0.0, "wrinkles at the cold case",
                                                                                               "not met: an empty tube")):
        dash.set_number("gas_moles", moles)
        dash.wait_settled()
        assert (dash.page.locator("[data-testid=frame-status]").inner_text(), dash.metric("frame_verdict")) == ("FAIL", verdict)
        paper = page.locator("[data-testid=frame-paper-status]")
        assert paper.inner_text() == sub and "pass" not in (paper.get_attribute("class") or "")
        assert page.locator("#card-sizing .pass, #card-sizing .badge.pass").count() == 0  # nothing green under the failure
        assert dash.metric("hl_frame") == f"FAIL: {verdict}"


# --- finding 4: the headline outputs above the fold at 1920x1080 and 1280x720 -----------------------------
VISIBLE = """(name) => {
  const el = document.querySelector(`[data-headline="${name}"]`);
  if (!el) return null;
  const r = el.getBoundingClientRect();
  const hit = document.elementFromPoint(r.left + r.width / 2, r.top + r.height / 2);
  return { top: r.top, bottom: r.bottom, height: window.innerHeight, scrollY: window.scrollY, hit: Boolean(hit && el.contains(hit)),
           text: el.textContent };
}"""


@pytest.mark.parametrize("width, height", [(1920, 1080), (1280, 720)], ids=["1920x1080", "1280x720"])
def test_the_headline_outputs_are_visible_without_scrolling(ctx, open_dashboard, width, height):
    dash = open_dashboard(ctx)
    dash.page.set_viewport_size({"width": width, "height": height})
    dash.wait_refined()
    cards = {"reentry": dash.metric("reentry"), "settle": dash.metric("settle_closed")}
    for name in ("reentry", "lifetime", "frame", "settle"):
        seen = dash.page.evaluate(VISIBLE, name)
        assert seen is not None, name
        assert seen["scrollY"] == 0 and 0 <= seen["top"] and seen["bottom"] <= seen["height"] and seen["hit"], (name, seen)
        assert seen["text"] not in ("", "–"), (name, seen)
    assert dash.page.evaluate(VISIBLE, "reentry")["text"] == cards["reentry"]
    assert dash.page.evaluate(VISIBLE, "settle")["text"].startswith(cards["settle"])
    dash.page.close()


# --- finding 6: a partial share link merged onto the baseline; the editor works after it -------------------
def _link(server_url: str, state: dict) -> str:
    import base64
    import json

    return f"{server_url}/#state=" + base64.urlsafe_b64encode(json.dumps(state).encode()).decode().rstrip("=")


def test_a_partial_share_link_is_merged_onto_the_baseline_and_the_editor_follows(ctx, open_dashboard, server_url):
    from idsice_core.mission.scenario import baseline_scenario

    dash = open_dashboard(ctx, _link(server_url, {"scenario": {"orbit": {"perigee_alt_km": 300}}}))
    page = dash.page
    page.wait_for_selector("body[data-editor-ready='1']")
    dash.wait_settled()
    errors = [text for kind, text in dash.console if kind in ("pageerror", "error")]
    assert errors == []
    expected = baseline_scenario().to_json_dict()
    expected["orbit"]["perigee_alt_km"] = 300.0
    assert page.evaluate("() => window.idsice.state().scenario") == expected
    assert page.locator("#ed-orbit-perigee_alt_km").input_value() == "300"
    assert page.locator("#ed-elements tbody tr").count() == 2 * expected["spacecraft"]["sail_count"]
    # the editor still drives the state
    page.eval_on_selector("#ed-orbit-apogee_alt_km", "(el) => { el.value = '700'; el.dispatchEvent(new Event('change')); }")
    page.wait_for_function("() => window.idsice.state().scenario.orbit.apogee_alt_km === 700")
    dash.wait_settled()
    assert page.locator("#ed-orbit-perigee_alt_km").input_value() == "300"


def test_a_share_link_off_the_schema_names_its_fields_and_the_status_line_says_so(ctx, open_dashboard, server_url):
    page = ctx.new_page()
    page.goto(_link(server_url, {"scenario": {"orbit": {"perigee_alt_km": 5}, "orbitt": {}}}))
    page.wait_for_selector("body[data-ready='1']", timeout=60_000)
    message = page.locator("[data-testid=link-error]").inner_text()
    assert "orbit.perigee_alt_km: 5 is outside the range [100, 1000] km" in message and "orbitt: is no field of the scenario" in message
    status = page.locator("#status")
    assert "share link" in status.inner_text() and "error" in status.get_attribute("class")
    assert page.evaluate("() => window.idsice.state().scenario") is None  # nothing loaded from it
    page.close()


# --- finding 9: on a phone viser's own panel is hidden; the software-WebGL notice never covers the view ----
# --- finding 5: without a GPU the 3D view's frame rate is capped -------------------------------------------
def test_the_viewer_shows_the_scene_only_and_caps_its_frame_rate_without_a_gpu(ctx, open_dashboard):
    dash = open_dashboard(ctx)
    page = dash.page
    page.set_viewport_size({"width": 390, "height": 844})
    dash.wait_viewer()
    frame = page.frame_locator("#viewer")
    frame.locator("canvas").first.wait_for()
    viewer = next(f for f in page.frames if f is not page.main_frame)
    # viser's panel is in the page (built once connected), but not shown
    viewer.wait_for_function("() => [...document.querySelectorAll('button')].some((b) => b.textContent.trim() === 'Save Canvas')")
    shown = viewer.evaluate("""() => ['Save Canvas', 'Reset View', 'Dev Settings', 'Scene tree', 'Software WebGL rendering detected'].filter((t) =>
        [...document.querySelectorAll('*')].some((e) => e.children.length === 0 && e.textContent.trim() === t && e.getClientRects().length > 0
            && getComputedStyle(e).visibility !== 'hidden'))""")
    assert shown == []
    # the viewer runs in a process of its own (Origin-Agent-Cluster): its start, seconds of work under
    # software WebGL, no longer holds the dashboard's script (the first change after a load took 7 s)
    assert viewer.evaluate("() => window.originAgentCluster") is True
    found = viewer.evaluate("() => window.__IDSICE_VIEWER__")
    assert found["software"] is True and found["fpsCap"] == 10, found  # headless Chromium renders WebGL with SwiftShader
    frames = viewer.evaluate("() => new Promise((done) => { let n = 0; const t0 = performance.now(); "
                             "const tick = () => { n += 1; if (performance.now() - t0 < 2000) requestAnimationFrame(tick); else done(n); }; "
                             "requestAnimationFrame(tick); })")
    assert frames <= 2 * 10 + 2, frames
    page.wait_for_function("() => document.querySelector('[data-testid=viewer-note]') && !document.querySelector('[data-testid=viewer-note]').hidden")
    assert "software WebGL" in page.locator("[data-testid=viewer-note]").inner_text()
    # the wide layouts keep the panel (minimized, in its corner): only a phone hides it
    page.set_viewport_size({"width": 1280, "height": 900})
    assert viewer.evaluate("() => innerWidth") > 759


# --- finding 5: an overtaken curve is dimmed and marked "updating"; the status line says what is coming ----
SNAPSHOT_ON_UPDATE = """() => { window.__seen = null; window.IDSICE.onResults((kind) => {
  if (kind !== 'update' || window.__seen) return;
  const plot = document.querySelector('#plot-fig9');
  window.__seen = { updating: plot.dataset.updating, status: document.querySelector('#status').textContent,
    legend: [...plot.querySelectorAll('.u-legend .u-series .u-label')].map((e) => e.textContent) };
}); }"""


def test_an_overtaken_curve_is_dimmed_and_the_status_line_says_what_is_still_coming(dash):
    page = dash.page
    dash.wait_refined()
    assert page.evaluate("() => document.querySelector('#plot-fig9').dataset.updating") == ""
    page.evaluate(SNAPSHOT_ON_UPDATE)
    dash.set_number("q_angle", 3.0)
    page.wait_for_function("() => window.__seen !== null")
    seen = page.evaluate("() => window.__seen")
    closed = [f"{a} (closed loop)" for a in ("roll", "pitch", "yaw")]
    # the new linear curves beside the old closed loop: the old ones dimmed and named "updating"
    assert seen["updating"].split("|") == closed, seen
    assert [f"{c} (updating)" for c in closed] == [t for t in seen["legend"] if t.endswith("(updating)")], seen
    assert not any(t.endswith("(updating)") for t in seen["legend"] if "(linear)" in t), seen
    assert "still coming: closed loop, de-orbit, lifetime" in seen["status"], seen
    dash.wait_refined()
    assert page.evaluate("() => document.querySelector('#plot-fig9').dataset.updating") == ""
    assert page.locator("#status").inner_text().startswith("all results in")
    assert not any(t.endswith("(updating)") for t in page.eval_on_selector_all("#plot-fig9 .u-legend .u-label", "els => els.map((e) => e.textContent)"))


# --- finding 7: the realised torque beside the commanded, saturation and instability said, the linear model's limit --
def test_a_saturated_unstable_loop_says_so(dash):
    page = dash.page
    dash.wait_refined()
    assert dash.metric("attitude_status") == "SETTLED" and dash.metric("attitude_warning") == ""
    assert dash.metric("linear_valid").startswith("describes the loop")
    dash.set_number("r", 1e8)
    dash.set_number("q_angle", 1e4)
    dash.wait_settled()
    dash.wait_refined()
    assert dash.metric("settle_linear") == "12.0 s"  # the linear model alone settles ...
    assert dash.metric("linear_valid").startswith("does not describe the loop (180° apart)")  # ... but says nothing of the loop
    from idsice_core.mission.evaluate import evaluate_part
    from idsice_core.mission.scenario import load_scenario

    # a tumbling loop is chaotic: its peaks are the core's own for this scenario, not literals
    core = evaluate_part("attitude", load_scenario({"attitude": {"lqr": {"r": 1e8, "q_angle": 1e4}}}))
    commanded, realised = (float(x) for x in dash.metric("peak_torque").removesuffix(" N m").split(" / "))
    assert commanded == pytest.approx(core.peak_torque_Nm, rel=1e-2) and realised == pytest.approx(core.peak_torque_realised_Nm, rel=1e-2)
    assert commanded > 100 * realised  # the command far beyond what the sails can make
    assert dash.metric("attitude_status") == "DIVERGES"
    warning = dash.metric("attitude_warning")
    assert "Saturated" in warning and "100 % of the run" in warning and "Unstable" in warning


# --- finding 1: a pin applies only where its source does, and the card and the table say which Cd A each used ----
def test_the_de_orbit_card_says_which_drag_area_it_used_and_a_pin_where_it_applies(dash):
    from idsice_core.mission.evaluate import evaluate_part
    from idsice_core.mission.scenario import baseline_scenario, load_scenario

    page = dash.page
    page.wait_for_selector("body[data-editor-ready='1']")
    dash.wait_refined()
    base = evaluate_part("deorbit", baseline_scenario())
    assert dash.metric("cd_area") == f"{base.cd_area_m2:.4g} m²: the pinned Cd on the model's area"  # Table 3's Cd A
    assert "(the face-on de-orbit's, every element healthy)" in page.locator("[data-testid=pins-card-deorbit]").inner_text()
    row = page.locator("[data-testid=element-s0e1]")
    row.locator("input[type=text]").fill("60")
    row.locator("input[type=checkbox]").check()
    page.wait_for_function("() => window.idsice.state().scenario.attitude.failed_elements.length === 1")
    dash.wait_settled()
    dash.wait_refined()
    stuck = evaluate_part("deorbit", load_scenario({"attitude": {"failed_elements": [{"sail": 0, "element": 1, "stuck_deg": 60}]}}))
    assert stuck.drag_source == "model" and stuck.cd_area_m2 < base.cd_area_m2
    assert dash.metric("cd_area") == (f"{stuck.cd_area_m2:.4g} m²: the drag model; the pin deorbit.cd not applied to this "
                                      "attitude (the face-on de-orbit's)")
    assert dash.metric("reentry") == f"{stuck.reentry_s / 3600:.2f} h" != f"{base.reentry_s / 3600:.2f} h"  # the failure shows
    assert "(pinned)" not in dash.metric("ballistic").split(",")[1]  # the Cd flown is the model's
    # the redundancy table shows each row's Cd A and drag_source: tests/browser/test_editor.py (it computes the table once)
