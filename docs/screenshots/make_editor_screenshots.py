"""Regenerate the screenshots of the scenario editor and of the A/B comparison.

Run from the repository root: ``python docs/screenshots/make_editor_screenshots.py``. It starts
``python -m app.server`` on free loopback ports, opens the orbit and deorbit sections with an
out-of-range perigee, one stuck element and the redundancy table, then pins the baseline as A
and doubles the sail scale; it writes ``docs/screenshots/editor.png``, ``compare.png`` and
``compare-plots.png``.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))  # run as a script from anywhere: the harness lives in tests/

from tests.browser.harness import fresh_chromium, running_server  # noqa: E402

WAIT_MS = 300_000
REFINED = "() => document.body.dataset.refinedSeq === String(window.idsice.scenarioSeq())"


def main() -> int:
    from playwright.sync_api import sync_playwright

    with running_server() as url, sync_playwright() as p, fresh_chromium(p, {"width": 1400, "height": 1000}) as ctx:
        page = ctx.new_page()
        page.set_default_timeout(WAIT_MS)
        page.goto(url + "/")
        page.wait_for_selector("body[data-ready='1']")
        page.wait_for_selector("body[data-editor-ready='1']")
        page.wait_for_function(REFINED)
        # the comparison: the baseline pinned as A, then twice the sail area
        page.click("[data-testid=btn-pin-a]")
        page.wait_for_selector("body[data-compare-ready='1']")
        page.fill("#num-sail_scale", "2")
        page.press("#num-sail_scale", "Enter")
        page.wait_for_function(REFINED)
        page.locator("#compare").screenshot(path=str(HERE / "compare.png"))
        page.locator("#plots").screenshot(path=str(HERE / "compare-plots.png"))
        # the editor: an out-of-range perigee (refused, not sent), a stuck element, the redundancy table
        page.click("[data-testid=btn-clear-a]")
        for section in ("orbit", "deorbit"):
            page.click(f"#editor details[data-section='{section}'] > summary")
        page.fill("#ed-orbit-perigee_alt_km", "1500")
        page.press("#ed-orbit-perigee_alt_km", "Tab")
        row = page.locator("[data-testid=element-s1e2]")
        row.locator("input[type=text]").fill("60")
        row.locator("input[type=checkbox]").check()
        page.wait_for_function("() => window.IDSICE.getScenario().attitude.failed_elements.length === 1")
        page.click("[data-testid=btn-redundancy]")
        page.wait_for_function("() => document.querySelectorAll('#ed-redundancy tbody tr').length > 0")
        page.locator("#editor").screenshot(path=str(HERE / "editor.png"))
        for name in ("compare", "compare-plots", "editor"):
            print("wrote", HERE / f"{name}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
