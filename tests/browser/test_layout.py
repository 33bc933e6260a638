"""Every screen (issue 15, item 6): the dashboard and the study page at 1920x1080, 1280x720 and
390x844 (a phone), in real Chromium against the real server.

At each size: a screenshot (in pytest's tmp_path), no horizontal scrolling
(``document.documentElement.scrollWidth <= innerWidth``), every section, card, plot box and
plot canvas inside the viewport's width, and the main view (the 3D iframe and its canvas; the
study page's plot) of a non-zero size and either >= 60 % of the width or stacked full-width.
"""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.browser

SIZES = [(1920, 1080), (1280, 720), (390, 844)]

#: What must stay inside the viewport's width (a table may scroll inside its own box).
BOXES = "header, main, section, .card, .plot, .plot canvas, .uplot, #viewer, #plot, #plot canvas, fieldset, #colorbar, #table-wrap"

OVERFLOW = """(selector) => {
  const width = window.innerWidth;
  const out = [];
  for (const el of document.querySelectorAll(selector)) {
    const r = el.getBoundingClientRect();
    if (r.width === 0 && r.height === 0) continue;  // not shown
    if (r.left < -0.5 || r.right > width + 0.5) out.push(`${el.tagName.toLowerCase()}#${el.id}.${el.className}: ${r.left.toFixed(0)}..${r.right.toFixed(0)}`);
  }
  return { scrollWidth: document.documentElement.scrollWidth, innerWidth: width, outside: out };
}"""


def check_no_overflow(page) -> dict:
    got = page.evaluate(OVERFLOW, BOXES)
    assert got["scrollWidth"] <= got["innerWidth"], got
    assert got["outside"] == [], got
    return got


def assert_main_view(box: dict, width: int, what: str) -> None:
    """>= 60 % of the width, or full-width (stacked: all but the page's margins)."""
    assert box["width"] > 0 and box["height"] > 0, (what, box)
    assert box["width"] >= 0.6 * width or box["width"] >= width - 40, (what, box, width)


@pytest.fixture()
def browser_ctx(new_browser):
    return new_browser()


@pytest.mark.parametrize("width, height", SIZES, ids=[f"{w}x{h}" for w, h in SIZES])
def test_the_dashboard_holds_on_every_screen(browser_ctx, server_url, tmp_path, width, height):
    page = browser_ctx.new_page()
    page.set_viewport_size({"width": width, "height": height})
    page.goto(server_url + "/")
    page.wait_for_selector("body[data-ready='1']", timeout=60_000)
    page.wait_for_function("() => document.body.dataset.refinedSeq === String(window.idsice.scenarioSeq())", timeout=180_000)
    page.wait_for_function("() => [...document.querySelectorAll('.plot')].filter((p) => p.querySelector('.uplot')).length >= 7",
                           timeout=60_000)
    canvas = page.frame_locator("#viewer").locator("canvas").first
    canvas.wait_for(timeout=60_000)
    page.screenshot(path=str(tmp_path / f"dashboard-{width}x{height}.png"), full_page=True)
    check_no_overflow(page)
    assert_main_view(page.locator("#viewer").bounding_box(), width, "3D iframe")
    inner = canvas.bounding_box()
    assert inner["width"] > 0.9 * page.locator("#viewer").bounding_box()["width"] and inner["height"] > 200, inner
    # readable: every card and plot at least 240 px wide, no card or plot cut (its content fits its box)
    boxes = page.evaluate("""() => [...document.querySelectorAll('.card, .plot')].map((el) => ({
        id: el.id, width: el.getBoundingClientRect().width, cut: el.scrollWidth > el.clientWidth + 1 }))""")
    assert len(boxes) >= 11 and all(b["width"] >= 240 and not b["cut"] for b in boxes), boxes
    fonts = page.evaluate("() => [...document.querySelectorAll('.card dd, .card dt, .plot h3')].map((e) => parseFloat(getComputedStyle(e).fontSize))")
    assert min(fonts) >= 11, min(fonts)
    if width < 760:  # a phone: the 3D view stacks full-width first, the cards and plots under it
        order = [page.locator(s).bounding_box()["y"] for s in ("#viewer-pane", "#controls", "#cards", "#plots")]
        assert order == sorted(order), order
    page.close()


@pytest.mark.parametrize("width, height", SIZES, ids=[f"{w}x{h}" for w, h in SIZES])
def test_the_study_page_holds_on_every_screen(browser_ctx, server_url, tmp_path, width, height):
    import httpx

    with httpx.Client(base_url=server_url, timeout=30) as http:
        job = http.post("/api/v1/studies", json={
            "name": "layout", "axes": [{"path": "deorbit.mass_kg", "values": [1.5, 2.0, 2.5]},
                                       {"path": "environment.f107", "values": [70.0, 150.0], "linked": ["environment.f107a"]}],
            "outputs": ["sizing.total_mass_kg", "deorbit.reentry_s"]}).json()
    page = browser_ctx.new_page()
    page.set_viewport_size({"width": width, "height": height})
    page.goto(f"{server_url}/study.html#job={job['id']}")
    page.wait_for_function("() => { const s = document.querySelector('#job-line .state'); return s && s.textContent === 'done'; }",
                           timeout=180_000)
    page.wait_for_function("() => (document.querySelector('#plot').dataset.drawn || '').length > 0", timeout=60_000)
    page.screenshot(path=str(tmp_path / f"study-{width}x{height}.png"), full_page=True)
    check_no_overflow(page)
    assert_main_view(page.locator("#results").bounding_box(), width, "results column")
    plot = page.locator("#plot canvas").first.bounding_box()
    assert plot["width"] >= 0.9 * page.locator("#plot").bounding_box()["width"] and plot["height"] >= 300, plot
    assert page.locator("#colorbar").is_visible()  # 2-D: the heat map's colour bar
    page.close()
