"""Regenerate the dashboard screenshots (one per mode) with the real server and headless Chromium.

Run from the repository root: ``python docs/screenshots/make_screenshots.py``. It starts
``python -m app.server`` on free loopback ports and writes ``docs/screenshots/<mode>.png``.
"""

from __future__ import annotations

import io
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))  # run as a script from anywhere: the harness lives in tests/

from tests.browser.harness import fresh_chromium, running_server  # noqa: E402

#: (file name, mode, view, playback time as a fraction of the run, attitude exaggeration)
SHOTS = [
    ("mode-cs", "CS", "spacecraft", 0.0, 1),
    ("mode-deploy", "DEPLOY", "spacecraft", 0.55, 1),
    ("mode-of", "OF", "spacecraft", 0.0, 1),
    ("mode-ac", "AC", "spacecraft", 0.02, 20),
    ("mode-do", "DO", "spacecraft", 0.0, 1),
    ("orbit-view", "DO", "orbit", 0.6, 1),
]


def _pixels(page) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.locator("#viewer").screenshot())).convert("RGB"), dtype=np.int16)


def _wait_still(page, timeout_s: float = 60.0) -> None:
    """Until two shots of the 3D view agree (the scene has been drawn)."""
    previous, deadline = None, time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        shot = _pixels(page)
        if previous is not None and np.mean(np.max(np.abs(shot - previous), axis=-1) > 24) < 0.002 and shot.std() > 5:
            return
        previous = shot
        time.sleep(0.5)


def main() -> int:
    from playwright.sync_api import sync_playwright

    with running_server() as url, sync_playwright() as p, fresh_chromium(p, {"width": 1400, "height": 1000}) as ctx:
        page = ctx.new_page()
        page.goto(url + "/")
        page.wait_for_selector("body[data-ready='1']", timeout=120_000)
        page.wait_for_function("document.body.dataset.refinedSeq === String(window.idsice.scenarioSeq())", timeout=300_000)
        page.frame_locator("#viewer").locator("canvas").first.wait_for(timeout=60_000)
        close = page.frame_locator("#viewer").locator(".mantine-Notification-closeButton")
        if close.count():
            close.first.click()  # the "software WebGL" notice of headless Chromium
        for name, mode, view, fraction, exaggeration in SHOTS:
            page.select_option("#ctl-view", view)
            page.select_option("#ctl-mode", mode)
            page.wait_for_function("document.body.dataset.shownSeq === String(window.idsice.seq())")
            page.eval_on_selector("#ctl-exaggeration", "(el, v) => { el.value = String(v); el.dispatchEvent(new Event('input')); }",
                                  float(np.log10(exaggeration)))
            if fraction:
                page.eval_on_selector("#ctl-time", "(el, f) => { el.value = String(f * Number(el.max)); el.dispatchEvent(new Event('input')); }",
                                      fraction)
            _wait_still(page)
            page.screenshot(path=str(HERE / f"{name}.png"), full_page=True)
            print("wrote", HERE / f"{name}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
