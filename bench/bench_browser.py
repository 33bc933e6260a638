"""Dashboard latency in real headless Chromium: slider change -> updated metric card.

Starts the real server (``python -m app.server``: uvicorn + viser) on free loopback ports,
opens the dashboard, then moves the LQR q_angle log slider (and, for comparison, the
frame-gas slider) many times. For each move it measures, inside the page:

* end to end: from dispatching the slider's ``input`` event to the moment the page shows
  the answer for that state (``body[data-shown-seq]`` equals the new sequence number, set
  right after the cards and plots are redrawn);
* server time: the ``Server-Timing: app;dur=`` of that ``/update`` request (the whole ASGI
  app, handler included) and the handler's own ``server_ms``.

Run: ``python bench/bench_browser.py [--moves 40]``. Prints median, p95 and min.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # run as a script from anywhere: the harness lives in tests/

from tests.browser.harness import fresh_chromium, running_server  # noqa: E402

#: One move, timed in the page: returns [end-to-end ms, Server-Timing app ms, handler ms].
MOVE_JS = """
async ([control, position]) => {
  const el = document.querySelector(`#ctl-${control}`);
  const target = window.idsice.seq() + 1;
  const shown = new Promise((resolve) => {
    const obs = new MutationObserver(() => {
      if (document.body.dataset.shownSeq === String(target)) { obs.disconnect(); resolve(performance.now()); }
    });
    obs.observe(document.body, { attributes: true, attributeFilter: ["data-shown-seq"] });
  });
  performance.clearResourceTimings();
  const t0 = performance.now();
  el.value = String(position);
  el.dispatchEvent(new Event("input", { bubbles: true }));
  const t1 = await shown;
  const entry = performance.getEntriesByType("resource").filter((e) => e.name.endsWith("/update")).pop();
  const app = entry && entry.serverTiming.find((s) => s.name === "app");
  const status = document.querySelector("#status").textContent;
  const handler = Number((/updated in ([0-9.]+) ms/.exec(status) || [0, NaN])[1]);
  return [t1 - t0, app ? app.duration : NaN, handler];
}
"""


def _summary(name: str, values) -> str:
    v = np.asarray(values, float)
    return f"{name:<34} median {np.median(v):7.1f} ms   p95 {np.percentile(v, 95):7.1f} ms   min {v.min():7.1f} ms   (n = {v.size})"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--moves", type=int, default=40, help="slider moves per control")
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    with running_server() as url, sync_playwright() as p, fresh_chromium(p, {"width": 1280, "height": 900}) as ctx:
        page = ctx.new_page()
        page.goto(url + "/")
        page.wait_for_selector("body[data-ready='1']", timeout=120_000)
        page.wait_for_function("() => document.querySelector('[data-metric=settle_linear]').textContent !== '–'", timeout=120_000)
        page.wait_for_function("() => document.body.dataset.refinedSeq === String(window.idsice.scenarioSeq())", timeout=300_000)
        rng = np.random.default_rng(0)
        for control, low, high in (("q_angle", -3.0, 3.0), ("gas_moles", 5.0, 15.0)):
            page.evaluate(MOVE_JS, [control, (low + high) / 2])  # warm-up
            rows = []
            for position in rng.uniform(low, high, args.moves):
                rows.append(page.evaluate(MOVE_JS, [control, round(float(position), 2)]))
                time.sleep(0.05)
            rows = np.array(rows)
            print(f"-- {control} slider ({args.moves} moves; the refine of each state runs in the background)")
            print(_summary("slider -> card (end to end)", rows[:, 0]))
            print(_summary("server, whole app (Server-Timing)", rows[:, 1]))
            print(_summary("server, /update handler", rows[:, 2]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
