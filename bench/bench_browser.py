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
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
CHROMIUM = os.environ.get("IDSICE_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run"]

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


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start_server() -> tuple[subprocess.Popen, str, str]:
    store = tempfile.mkdtemp(prefix="idsice-bench-")
    port, viewer = _free_port(), _free_port()
    proc = subprocess.Popen([sys.executable, "-m", "app.server", "--port", str(port), "--viewer-port", str(viewer)], cwd=REPO,
                            env={**os.environ, "IDSICE_STORE_DIR": store}, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    for _ in range(300):
        try:
            urllib.request.urlopen(url + "/api/v1/health", timeout=1)
            return proc, url, store
        except OSError:
            time.sleep(0.2)
    proc.kill()
    raise SystemExit("server did not start")


def _summary(name: str, values) -> str:
    v = np.asarray(values, float)
    return f"{name:<34} median {np.median(v):7.1f} ms   p95 {np.percentile(v, 95):7.1f} ms   min {v.min():7.1f} ms   (n = {v.size})"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--moves", type=int, default=40, help="slider moves per control")
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    proc, url, store = _start_server()
    profile = tempfile.mkdtemp(prefix="idsice-bench-chromium-")
    try:
        with sync_playwright() as p:
            ctx = p.chromium.launch_persistent_context(profile, executable_path=CHROMIUM, args=ARGS, headless=True,
                                                       viewport={"width": 1280, "height": 900})
            page = ctx.new_page()
            page.goto(url + "/")
            page.wait_for_selector("body[data-ready='1']", timeout=120_000)
            page.wait_for_function("document.querySelector('[data-metric=settle_linear]').textContent !== '–'", timeout=120_000)
            page.wait_for_function("document.body.dataset.refinedSeq === String(window.idsice.scenarioSeq())", timeout=300_000)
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
            ctx.close()
    finally:
        proc.terminate()
        proc.wait(timeout=10)
        shutil.rmtree(profile, ignore_errors=True)
        shutil.rmtree(store, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
