"""The load test of issue 8 while the attacks of issue 17 run (loopback only).

One real ``idsice serve`` (:func:`tests.app.load_client.running_server`). Phase 1: the
honest users alone (the dashboard users of :mod:`tests.app.load_client` and a ``/health``
prober, every 0.2 s). Phase 2: the same users while every attack runs at once, each from its
own thread:

- ``deorbit``: 42 slow ``POST /deorbit`` in flight (the issue's 83 s scenario), hung up and
  sent again every 10 s;
- ``keys``: bodies of 90,000 unknown keys, back to back;
- ``study``: 8-axis studies of 10,000 values each, one after another (each purged);
- ``viewer_big``: 4 viewer websockets sending 49 MiB messages, again and again;
- ``viewer_many``: 1000 viewer connections opened and held;
- ``half_sent``: 3000 connections that send half a request head;
- ``refines``: one tab with two slow refines in flight at any time;

and those of issue 28:

- ``update_flood`` (finding 2): one live session, 100 connections looping ``/update`` with a
  rising ``seq``, each scenario a cache miss (16 sails, 5000 series points, a finite horizon);
- ``downloads`` (finding 2): 100 connections downloading a finished study's CSV, again and again;
- ``store_fill`` (finding 3): 4 connections storing 7 kB scenarios, each new, back to back,
  into a store of STORE_MAX_BYTES (so that it fills within the run: the least recently used go);
- ``resume_race`` (finding 1): a 2000-case study (4 chunks) DELETEd 0.5-1.3 s after its start,
  then at once resumed (twice, concurrently); every job that ends ``done`` is checked: rows =
  cases (a lost chunk is counted, and is an error of the run);
- ``purge_race`` (finding 4): a study purged while two resumes race it; every 5xx counted;
- ``cross_site`` (finding 9): a stored scenario's report asked for with ``Sec-Fetch-Site:
  cross-site`` (an ``<img>`` on a foreign page), again and again.

Targets (issues 17 and 28): the honest users' ``/health`` and live ``/update`` p95 at most 3x
and their ``/evaluate`` p95 at most 5x their phase-1 values, zero honest errors, and the
server's memory within 100 MB of its start once the attacks have stopped (10 s later). Usage: ``python bench/bench_attack.py [--clients 10]
[--duration-s 60] [--json FILE]``. The defaults are the reference: under attack the users
wait ~38 s for each ``/evaluate``, so a run of 30 s rests its attacked ``/update`` p95 on
~200-250 requests (printed as ``n``), and its ratio moves by about x1.5 from run to run.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import queue
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

import httpx  # noqa: E402
import numpy as np  # noqa: E402
import psutil  # noqa: E402

from bench.attacks import ATTACKS  # noqa: E402
from tests.app.load_client import latency_table, run_clients, running_server, warm_up  # noqa: E402


class Health:
    """GET /api/v1/health every 0.2 s: latencies and errors."""

    def __init__(self, url: str) -> None:
        self.url, self.lat, self.errors, self.stop = url, [], 0, threading.Event()

    def run(self) -> None:
        with httpx.Client(base_url=self.url, timeout=30) as http:
            while not self.stop.wait(0.2):
                t0 = time.perf_counter()
                try:
                    ok = http.get("/api/v1/health").status_code == 200
                except httpx.HTTPError:
                    ok = False
                self.lat.append((time.perf_counter() - t0) * 1e3)
                self.errors += not ok


def _attacker(url: str, names: list[str], nice: int, stop_event, results) -> None:
    """The attacks ``names``, each from its own thread, in a process of their own (as attackers
    are: their threads must not share the honest users' interpreter lock), until ``stop_event``.

    The process starts a session of its own, as a program started by another user or from
    another terminal does: with the kernel's autogroup scheduling it then shares the CPU with
    the server and with the honest users' process as a peer. In the bench's session its
    threads took the honest users' own share of the CPU, and their measured latencies grew
    with the attacker's load, whatever the server did."""
    try:
        os.setsid()
    except OSError:  # already a session leader
        pass
    if nice:
        os.nice(nice)
    stop, counts = threading.Event(), {k: 0 for k in names}
    for name in names:
        threading.Thread(target=ATTACKS[name], args=(url, stop, counts), name=name, daemon=True).start()
    stop_event.wait()
    stop.set()
    results.put(counts)


def phase(url, clients, duration_s, attacks: list[str], proc, attacker_nice: int = 0) -> dict:
    """One timed phase. Each starts as warm as the first: the baseline's parts are computed
    again first (:func:`warm_up`), since the phase before pushed them out of the live cache.
    Without it only the calm phase started warm, and the attacked phase's first refines (all
    the users' at once, ~1 s each) set its /update p95 (all 20 of the slowest 5 % of one
    run's updates fell in the 0.5 s after them)."""
    warm_up(url)
    health = Health(url)
    threading.Thread(target=health.run, daemon=True).start()
    context = multiprocessing.get_context("spawn")
    stop_event, results = context.Event(), context.Queue()
    attacker = None
    if attacks:
        attacker = context.Process(target=_attacker, args=(url, attacks, attacker_nice, stop_event, results), daemon=True)
        attacker.start()
        time.sleep(8)  # the attacks under way before the honest users are timed
    rss = []
    sampler_stop = threading.Event()

    def sample():
        while not sampler_stop.wait(0.5):
            try:
                rss.append(psutil.Process(proc.pid).memory_info().rss / 2**20)
            except psutil.Error:
                pass
    threading.Thread(target=sample, daemon=True).start()
    health.lat.clear()
    recorders, wall, _ = run_clients(url, clients, duration_s, budget=int(40 * duration_s))
    health.stop.set()
    sampler_stop.set()
    counts = {}
    if attacker is not None:
        stop_event.set()
        try:
            counts = results.get(timeout=30)
        except queue.Empty:
            counts = {"note": "the attacker did not report"}
        attacker.join(10)
        if attacker.is_alive():
            attacker.kill()
    rss_after = None
    if attacks:
        time.sleep(AFTER_S)  # the attacks have stopped: what the server keeps
        try:
            rss_after = psutil.Process(proc.pid).memory_info().rss / 2**20
        except psutil.Error:
            pass
    table = latency_table(recorders)
    return {"attacks": attacks, "update": table["update"], "refine": table["refine"], "evaluate": table["evaluate"],
            "health": {"n": len(health.lat), "errors": health.errors, "p50_ms": float(np.percentile(health.lat, 50)),
                       "p95_ms": float(np.percentile(health.lat, 95))},
            "errors": sum(r["errors"] for r in table.values()) + health.errors, "attacks_sent": counts,
            "errors_by_kind": {kind: r["errors"] for kind, r in table.items() if r["errors"]} | ({"health": health.errors} if health.errors else {}),
            "error_messages": [e for rec in recorders for e in rec.errors][:20],
            "main_rss_mb_max": max(rss) if rss else None, "main_rss_mb_after": rss_after, "wall_s": wall}


def _ratio(attacked: dict, calm: dict, kind: str) -> float | None:
    a, c = attacked[kind]["p95_ms"], calm[kind]["p95_ms"]
    return None if a is None or not c else a / c


def _ms(value) -> str:
    return "-" if value is None else f"{value:.1f}"


#: The targets: p95 under attack over calm, at most (issue 17: /health and /update; issue 28: /evaluate).
TARGETS = {"health": 3.0, "update": 3.0, "evaluate": 5.0}
#: Most growth of the server's memory from its start, once the attacks have stopped, MB.
MEMORY_TARGET_MB = 100.0
#: How long after the attacks the server's memory is read, s.
AFTER_S = 10.0
#: The bench server's scenario store: small enough that store_fill fills it within a run.
STORE_MAX_BYTES = 8 << 20


def judge(calm: dict, attacked: dict, rss_start: float | None = None) -> tuple[bool, dict]:
    """Whether the honest users held (the p95 ratios of TARGETS, no honest errors, no lost
    chunk nor 5xx in the races, memory within MEMORY_TARGET_MB of the start), and the ratios."""
    ratios = {kind: _ratio(attacked, calm, kind) for kind in TARGETS}
    sent = attacked["attacks_sent"]
    broken = sum(v for k, v in sent.items() if "LOST CHUNK" in k or k.endswith("5xx") or k.endswith(" 500"))
    growth = None if rss_start is None or attacked.get("main_rss_mb_after") is None else attacked["main_rss_mb_after"] - rss_start
    ratios["memory_mb"] = growth
    met = (attacked["errors"] == 0 and broken == 0 and all(ratios[k] is not None and ratios[k] <= t for k, t in TARGETS.items())
           and (growth is None or growth <= MEMORY_TARGET_MB))
    return met, ratios


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=10)
    parser.add_argument("--duration-s", type=float, default=60.0)
    parser.add_argument("--attacks", default=",".join(ATTACKS), help="comma-separated subset of: " + ", ".join(ATTACKS))
    parser.add_argument("--each", action="store_true", help="also run each attack alone after all of them at once")
    parser.add_argument("--attacker-nice", type=int, default=0, help="nice increment of the attacker process")
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    names = [n for n in args.attacks.split(",") if n]
    unknown = set(names) - set(ATTACKS)
    if unknown:
        parser.error(f"unknown attacks {sorted(unknown)}; choose from {', '.join(ATTACKS)}")
    runs = [names] + ([[n] for n in names] if args.each and len(names) > 1 else [])
    os.environ["IDSICE_STORE_MAX_BYTES"] = str(STORE_MAX_BYTES)  # read by the server's settings
    with running_server() as server:
        warm_up(server.url)
        rss_start = psutil.Process(server.process.pid).memory_info().rss / 2**20
        calm = phase(server.url, args.clients, args.duration_s, [], server.process)
        attacked_runs = [phase(server.url, args.clients, args.duration_s, run, server.process, args.attacker_nice) for run in runs]
    report = {"clients": args.clients, "duration_s": args.duration_s, "attacker_nice": args.attacker_nice, "calm": calm,
              "attacked": attacked_runs, "main_rss_mb_start": rss_start}
    print(f"calm: health p50/p95 {_ms(calm['health']['p50_ms'])}/{_ms(calm['health']['p95_ms'])} ms, update "
          f"{_ms(calm['update']['p50_ms'])}/{_ms(calm['update']['p95_ms'])} ms (n {calm['update']['n']}), refine p95 {_ms(calm['refine']['p95_ms'])}, "
          f"evaluate p95 {_ms(calm['evaluate']['p95_ms'])} ms, errors {calm['errors']}")
    met_all = True
    for attacked in attacked_runs:
        met, ratios = judge(calm, attacked, rss_start)
        met_all = met_all and met
        label = "all at once" if len(attacked["attacks"]) > 1 else attacked["attacks"][0]
        print(f"{label}: health p50/p95 {_ms(attacked['health']['p50_ms'])}/{_ms(attacked['health']['p95_ms'])} ms "
              f"(x{_ms(ratios['health'])}), update {_ms(attacked['update']['p50_ms'])}/{_ms(attacked['update']['p95_ms'])} ms "
              f"(x{_ms(ratios['update'])}, n {attacked['update']['n']}), refine p95 {_ms(attacked['refine']['p95_ms'])}, evaluate p95 "
              f"{_ms(attacked['evaluate']['p95_ms'])} ms (x{_ms(ratios['evaluate'])}, n {attacked['evaluate']['n']}), honest errors "
              f"{attacked['errors']} {attacked['errors_by_kind']}, sent {attacked['attacks_sent']}, main RSS start {_ms(rss_start)} MB, max "
              f"{_ms(attacked['main_rss_mb_max'])} MB, {AFTER_S:g} s after {_ms(attacked['main_rss_mb_after'])} MB "
              f"(+{_ms(ratios['memory_mb'])}): {'met' if met else 'NOT met'}")
        for message in attacked["error_messages"]:
            print(f"  honest error: {message[:300]}")
    print("targets (p95 /health, /update <= 3x, /evaluate <= 5x calm, no honest errors, no lost chunk or 5xx in the races, "
          f"memory within {MEMORY_TARGET_MB:g} MB of the start): " + ("met" if met_all else "NOT met"))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    return 0 if met_all else 1


if __name__ == "__main__":
    sys.exit(main())
