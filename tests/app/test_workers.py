"""app.compute.workers.WorkerPool: where a task's outcome is set, and how often the pool's thread wakes.

A Future's done callbacks run in the thread that sets it. The pool's thread set outcomes while
holding the pool's lock, and the live cache's callback then took the cache's lock; the event
loop's thread, holding the cache's lock, waited in ``submit()`` for the pool's: the two
threads waited for each other and the whole server froze (the 20-user load test, about a
quarter of its runs, until 2026-12-18). Real worker processes, no mocks.
"""

from __future__ import annotations

import os
import threading
import time

import pytest

from app.compute.workers import WorkerPool


@pytest.fixture
def pool():
    pool = WorkerPool("test", 1)
    yield pool
    pool.close()


def _callback_can_take_the_pool_lock(pool: WorkerPool, future) -> bool:
    """Whether ``future``'s done callback could take the pool's lock (False: it ran under it)."""
    taken = threading.Event()
    could = []

    def callback(_):
        got = pool._lock.acquire(timeout=2.0)
        if got:
            pool._lock.release()
        could.append(got)
        taken.set()

    future.add_done_callback(callback)
    assert taken.wait(60), "the task never finished"
    return could[0]


def test_a_result_is_set_outside_the_pool_lock(pool):
    future = pool.submit("tab-a", os.getpid)
    assert _callback_can_take_the_pool_lock(pool, future)
    assert future.result() != os.getpid()  # it ran in a worker process


def test_an_error_is_set_outside_the_pool_lock(pool):
    future = pool.submit("tab-a", int, "not a number")
    assert _callback_can_take_the_pool_lock(pool, future)
    with pytest.raises(ValueError, match="not a number"):
        future.result()


def test_a_task_past_its_budget_fails_outside_the_pool_lock(pool):
    from app.compute.workers import BudgetExceeded
    from tests.app.worker_tasks import spin

    future = pool.submit("tab-a", spin, 30.0, budget_s=0.3, label="deorbit")
    assert _callback_can_take_the_pool_lock(pool, future)
    with pytest.raises(BudgetExceeded, match=r"budget of 0\.3 s.*deorbit\.max_days"):
        future.result()


def test_the_pool_wakes_for_thresholds_not_on_a_fixed_tick():
    """A long task with nothing waiting wakes the pool's thread about once per MAX_POLL_S (it
    woke every POLL_S: 20 times a second, each time taking the interpreter lock from the live
    routes), and the budget is still met to within a poll of the CPU time."""
    from app.compute.workers import MAX_POLL_S, POLL_S, BudgetExceeded
    from tests.app.worker_tasks import spin

    pool = WorkerPool("test", 1)
    try:
        pool.run("warm", os.getpid)  # the worker started
        before = pool.stats["wakeups"]
        t0 = time.monotonic()
        assert pool.submit("tab-a", spin, 2.0, budget_s=30.0).result(timeout=120) > 0
        wall = time.monotonic() - t0  # 2 s or more: past LONG_TASK_CPU_S the task runs at LONG_TASK_NICE
        wakeups = pool.stats["wakeups"] - before
        # 2 CPU-s of spin: at most wall / MAX_POLL_S + the submit's and the result's wakes (+1 for
        # a slow fork), against wall / POLL_S (40 for 2 s) at a fixed tick
        assert wakeups <= wall / MAX_POLL_S + 3, (wakeups, wall)
        assert 2.0 / POLL_S > 10 * (2.0 / MAX_POLL_S)
        future = pool.submit("tab-a", spin, 30.0, budget_s=0.7)
        with pytest.raises(BudgetExceeded):
            future.result(timeout=60)
    finally:
        pool.close()


def test_a_long_task_yields_the_cpu_and_its_worker_is_not_reused():
    """Issue 28: a worker whose task passes LONG_TASK_CPU_S runs at LONG_TASK_NICE (42 slow
    de-orbits of one client, at the pool's own level, shared the CPU evenly with an honest
    /evaluate's quick parts), and is stopped after it (a process cannot raise its priority back)."""
    import psutil

    from app.compute.workers import LONG_TASK_CPU_S, LONG_TASK_NICE, MAX_POLL_S
    from tests.app.worker_tasks import spin_cpu

    pool = WorkerPool("test", 1)
    try:
        quick = pool.run("warm", os.getpid)  # a quick task: its worker is kept
        assert pool.processes() == [quick] and psutil.Process(quick).nice() < LONG_TASK_NICE
        # long enough for several of the pool's polls (at least one per MAX_POLL_S) after it
        # passes LONG_TASK_CPU_S: at 2 x LONG_TASK_CPU_S it could end before the pool's next look
        future = pool.submit("client-a", spin_cpu, LONG_TASK_CPU_S + 4 * MAX_POLL_S)
        niced = None
        for _ in range(1200):
            if future.done():
                break
            with pool._lock:
                busy = [w for w in pool._workers if w.task is not None and w.demoted]
            if busy:
                niced = psutil.Process(busy[0].process.pid).nice()
                break
            threading.Event().wait(0.1)
        assert niced == LONG_TASK_NICE
        # nice 19 gets ~1.5 % of a core beside busy processes at nice 0 (a loaded machine: 120 s timed out once)
        assert future.result(timeout=900) > 0
        assert quick not in pool.processes()  # stopped after its long task
        assert pool.run("again", os.getpid) != quick  # a fresh worker at the pool's level
    finally:
        pool.close()
