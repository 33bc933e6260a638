"""The disposal card's route: ``POST /live/sessions/{id}/disposal``, estimates streamed as they come.

The answer is NDJSON (``application/x-ndjson``): one line per estimate,
``{"seq", "stale": false, "disposal": DisposalEstimateResults, "server_ms"}``, the first after
:data:`~idsice_core.mission.disposal.FIRST_SLICE` samples, the last with ``final`` true: the
compliance Monte Carlo's own numbers for the scenario (:mod:`idsice_core.mission.disposal`).
A line ``{"seq", "stale": true}`` ends the stream once a newer scenario has arrived (its
estimates would be for a design the page no longer shows); ``{"seq", "stale": false, "error"}``
names a failure. The plan (the draws) and the slices of samples run in the refine workers, two
pieces at once (both cores; the first slice in two halves: :func:`~idsice_core.mission.disposal.pieces`),
within the compliance part's CPU-time budget; a newer scenario
cancels the slices under way within STALE_POLL_S (their workers stopped and replaced); the final estimate
and the plan are cached by the compliance part's inputs, so that a scenario seen before is
answered at once. A page that goes (or aborts the request for a newer scenario) cancels the
work still under way.
"""

from __future__ import annotations

import asyncio
import time
from collections import deque

import orjson
from fastapi import Request
from fastapi.responses import StreamingResponse
from starlette.concurrency import run_in_threadpool

from app.compute.pools import disposal_plan_of, disposal_slice_of
from app.http.errors import refuse_server_files
from idsice_core.errors import IdsiceError
from idsice_core.mission.disposal import estimate, pieces

from .models import DisposalIn, DisposalLineOut
from .routes import _BODY_ERRORS, _failure, _live, _ms, _session, router
from .sessions import part_key

#: Slices of samples in flight at once: one per core.
SLICES_IN_FLIGHT = 2
#: How often a stream waiting for a slice asks whether a newer scenario has arrived, s. A stale
#: slice is cancelled (its worker stopped) then, not when it ends: a 400-sample slice of the baseline
#: holds a refine worker for about a second, in which the next move's refine would wait for it.
STALE_POLL_S = 0.05
_NDJSON = {200: {"model": DisposalLineOut, "content": {"application/x-ndjson": {}},
                 "description": "one DisposalLineOut per line (NDJSON): the estimates, the final one last (or stale, or an error)"}}


def _line(obj: dict) -> bytes:
    return orjson.dumps(obj) + b"\n"


@router.post("/sessions/{session_id}/disposal", response_class=StreamingResponse, responses={**_BODY_ERRORS, **_NDJSON})
async def disposal(session_id: str, body: DisposalIn, request: Request):
    """The disposal probability for the scenario ``seq``, estimate after estimate (module docstring)."""
    live = _live(request)
    session = _session(request, session_id)
    refuse_server_files(body.scenario, ("body", "scenario"))
    return StreamingResponse(_estimates(live, session, session.owner or session_id, body.seq, body.scenario), media_type="application/x-ndjson")


async def _estimates(live, session, fairness: str, seq: int, scenario):
    """``fairness``: the worker queue's key (the tab, or its access key on a team server)."""
    start = time.perf_counter()
    if not session.refine_current(seq):
        yield _line({"seq": seq, "stale": True})
        return
    key = part_key("disposal", scenario)
    known = live.results.lookup("disposal", key)
    if known is not None:
        yield _line({"seq": seq, "stale": False, "disposal": known.to_json_dict(), "server_ms": _ms(start)})
        return
    pending: deque = deque()
    try:
        plan, _ = await live.results.get_async(
            "disposal.plan", key, lambda: live.worker.submit_disposal(fairness, disposal_plan_of, scenario))
        bounds = iter(pieces(plan.samples))
        days: list = []
        ok: list = []

        def launch() -> None:
            for first, last, shown in bounds:
                pending.append((live.worker.submit_disposal(fairness, disposal_slice_of, scenario, plan, first, last), shown))
                return

        for _ in range(SLICES_IN_FLIGHT):
            launch()
        while pending:
            head, shown = asyncio.wrap_future(pending[0][0]), pending[0][1]
            while not head.done():  # a newer scenario stops the slices under way at once, not after them
                await asyncio.wait([head], timeout=STALE_POLL_S)
                if not head.done() and not session.refine_current(seq):
                    yield _line({"seq": seq, "stale": True})
                    return
            got_days, got_ok = head.result()
            pending.popleft()
            launch()
            days += got_days
            ok += got_ok
            if not shown:  # the first half of the first slice: its estimate comes with the second
                continue
            if not session.refine_current(seq):
                yield _line({"seq": seq, "stale": True})
                return
            result = await run_in_threadpool(estimate, scenario, plan, days, ok)
            if result.final:
                live.results.remember("disposal", key, result)
            yield _line({"seq": seq, "stale": False, "disposal": result.to_json_dict(), "server_ms": _ms(start)})
    except (IdsiceError, ImportError, RuntimeError) as exc:
        yield _line({"seq": seq, "stale": False, "error": _failure("disposal", exc)})
    finally:
        for future, _ in pending:  # the page went, or a newer scenario replaced this one
            future.cancel()
