"""The server's worker processes: :class:`WorkerPool`, the pool both of the server's pools are (:mod:`app.compute.pools`).

Both are a :class:`WorkerPool`: worker processes that run the core's part functions
(:func:`idsice_core.mission.evaluate.evaluate_part`) on a pickled scenario, so their numbers
are those of the request's own thread. (The study backends live in :mod:`app.batch.backends`.)

What a :class:`WorkerPool` adds to a process pool (issue 17):

- **A CPU-time budget per task.** The pool reads each busy worker's CPU time (``/proc``) every
  POLL_S; a task past its budget has its worker killed (SIGKILL: a C loop cannot ignore it)
  and replaced, and fails with :class:`BudgetExceeded`, which names the budget's setting and
  the scenario field that drives the part's cost (:func:`cost_field`).
- **Cancellation.** ``future.cancel()`` works at any time: a queued task is dropped, a
  running one has its worker killed and replaced. The routes cancel the work of a client
  that has gone (:func:`app.http.unless_disconnected`).
- **Fairness.** Tasks wait in one queue per *key* (a live session, a REST client) and free
  workers take them round robin across the keys, so that one key's slow or many tasks
  cannot starve another's; ``per_key`` caps how many workers one key holds at once. A task
  past LONG_TASK_CPU_S no longer counts against the pool's ``size``: up to twice as many
  workers run while the others are busy with long tasks (the kernel shares the CPU between
  them), so a quick task does not wait for a slow one's budget.

Workers are forked from a ``forkserver`` that has imported the core and run one cheap
evaluation (:mod:`app.compute.warm`), so a replacement is ready in milliseconds, warm, and never
inherits the server's threads (uvicorn, viser). A worker exits when its pool's pipe closes
or its parent (the forkserver, which ends with the server) is gone.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from collections import OrderedDict, deque
from concurrent.futures import Future, InvalidStateError
from dataclasses import dataclass, field
from multiprocessing.connection import wait as wait_for_ready

from idsice_core.errors import IdsiceError

#: Modules the forkserver imports once; every worker is forked warm from it.
_PRELOAD = ["app.compute.warm"]
#: How often a busy worker's CPU time is read, s: at most every POLL_S, and at least every
#: MAX_POLL_S. In between the pool waits until a task could reach its budget or, while tasks
#: wait for a worker, LONG_TASK_CPU_S (a worker's CPU time grows by at most a second a
#: second: its numerics run on one thread). 42 slow de-orbits in flight woke the pool's
#: thread 114 times a second at a fixed POLL_S, each time taking the interpreter lock from
#: the live routes.
POLL_S = 0.05
MAX_POLL_S = 1.0
#: A task that has used this much CPU time is *long*: it no longer counts against the pool's
#: size, so that slow tasks do not hold every worker while quick ones wait.
LONG_TASK_CPU_S = 0.5
#: The nice level of a worker whose task has become long (past LONG_TASK_CPU_S): it yields the
#: CPU to the quick tasks of every key (42 slow de-orbits of one client at the pool's own level
#: took an honest /evaluate from 0.3 s to 38 s, issue 28). A process may lower its priority but
#: not raise it again, so such a worker is stopped once its task is done (a replacement is forked
#: warm in milliseconds).
LONG_TASK_NICE = 19
#: How often an idle worker checks that its parent (the forkserver) is still there, s.
PARENT_CHECK_S = 1.0

#: The scenario field whose value drives the cost of the tasks that are not parts (the parts
#: declare theirs: ``PartSpec.cost_field``), named by a budget error.
TASK_COST_FIELDS = {
    "report": "compliance.samples",
    "ephemeris": "deorbit.max_days",
    "failure_table": "spacecraft.sail_count",
}


def cost_field(label: str) -> str | None:
    """The scenario field whose value drives the cost of the task ``label`` (a part's name or a task's)."""
    from idsice_core.mission.evaluate import PART_SPECS

    spec = PART_SPECS.get(label)
    return spec.cost_field if spec is not None else TASK_COST_FIELDS.get(label)


class BudgetExceeded(IdsiceError):
    """A task used more CPU time than its budget; its worker was stopped.

    ``parameter`` is the scenario field that drives the cost, ``setting`` the
    :class:`app.settings.Settings` field of the budget."""

    def __init__(self, message: str, *, parameter: str | None, setting: str, budget_s: float) -> None:
        super().__init__(message, parameter=parameter)
        self.setting = setting
        self.budget_s = budget_s


class WorkerLost(RuntimeError):
    """A worker process died in the middle of a task (killed from outside, out of memory)."""


def _demote(worker) -> None:
    """Run ``worker`` at LONG_TASK_NICE, its scheduling group too (what the OS allows)."""
    worker.demoted = True
    pid = worker.process.pid
    try:
        os.setpriority(os.PRIO_PROCESS, pid, LONG_TASK_NICE)
    except (AttributeError, OSError):
        pass
    try:
        with open(f"/proc/{pid}/autogroup", "w") as group:
            group.write(str(LONG_TASK_NICE))
    except OSError:
        pass


def _cpu_seconds(pid: int) -> float | None:
    """User + system CPU seconds of process ``pid`` (Linux ``/proc``), or None."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as handle:
            data = handle.read()
    except OSError:
        return None
    fields = data[data.rindex(b")") + 2:].split()
    return (int(fields[11]) + int(fields[12])) / _TICKS


_TICKS = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


# --- the worker process ------------------------------------------------------------------------
def _worker_main(conn, nice: int) -> None:
    """A worker: run (function, args) messages until the pipe closes; answer each with
    ("ok", value) or ("error", exception, parameter)."""
    from app.compute.priority import lower_priority

    lower_priority(nice)  # below the server, in a scheduling group of its own
    parent = os.getppid()

    def watch_parent() -> None:  # the forkserver ends with the server; so do its children
        while os.getppid() == parent:
            time.sleep(PARENT_CHECK_S)
        os._exit(1)

    threading.Thread(target=watch_parent, name="idsice-parent-watch", daemon=True).start()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C of the server is the server's to handle
    while True:
        try:
            fn, args = conn.recv()
        except (EOFError, OSError):
            os._exit(0)
        try:
            answer = ("ok", fn(*args))
        except Exception as exc:  # noqa: BLE001 - sent back and raised in the caller
            answer = ("error", exc, getattr(exc, "parameter", None))
        try:
            conn.send(answer)
        except Exception as exc:  # noqa: BLE001 - an answer that does not pickle
            conn.send(("error", RuntimeError(f"{type(exc).__name__}: {exc}"), None))


# --- the pool ----------------------------------------------------------------------------------
def _resolve(future: Future, *, result=None, exception: BaseException | None = None) -> None:
    """Set a task's outcome unless it was cancelled meanwhile (by another thread)."""
    try:
        if exception is not None:
            future.set_exception(exception)
        else:
            future.set_result(result)
    except InvalidStateError:
        pass


@dataclass(eq=False)
class _Task:
    key: str
    fn: object
    args: tuple
    budget_s: float | None
    label: str
    setting: str | None = None  # the Settings field of budget_s, when not the pool's
    future: Future = field(default_factory=Future)


@dataclass(eq=False)
class _Worker:
    process: multiprocessing.process.BaseProcess
    conn: object
    task: _Task | None = None
    cpu_start: float = 0.0
    killed_for: str | None = None  # "budget" or "cancel" once the pool has killed it
    demoted: bool = False  # its task became long: it runs at LONG_TASK_NICE, and is stopped after it


def _context():
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before the forkserver imports numpy
    try:
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(_PRELOAD)
    except ValueError:  # no forkserver on this platform
        context = multiprocessing.get_context("spawn")
    return context


class WorkerPool:
    """``workers`` processes running tasks with a CPU-time budget, round robin across keys.

    name: for messages and thread names; nice: the workers' nice increment; per_key: the
    most workers one key may hold at once (None: no cap); budget_setting: the Settings field
    a :class:`BudgetExceeded` names. Workers start at the first task and stay.
    """

    def __init__(self, name: str, workers: int, *, nice: int = 0, per_key: int | None = None,
                 budget_setting: str = "cpu_budget_s") -> None:
        if workers < 1:
            raise ValueError(f"a worker pool needs at least one worker, got {workers}")
        self.name = name
        self.size = workers
        self.nice = nice
        self.per_key = per_key
        self.budget_setting = budget_setting
        self._lock = threading.Lock()
        self._queues: OrderedDict[str, deque[_Task]] = OrderedDict()
        self._running: dict[str, int] = {}
        self._workers: list[_Worker] = []
        #: Outcomes decided under the lock, set once it is released: a Future's done callbacks
        #: run where it is set, and a callback that takes another lock (the live cache's, whose
        #: holder may be waiting in submit() for this one) must not run under it.
        self._outcomes: list[tuple[Future, dict]] = []
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_w, False)
        self._closed = False
        self._thread: threading.Thread | None = None
        self.stats = {"started": 0, "done": 0, "killed_budget": 0, "killed_cancel": 0, "lost": 0, "dropped": 0, "wakeups": 0}
        #: (key, label) of each task as a worker took it, in order (the tests read the fairness from it).
        self.started: deque[tuple[str, str]] = deque(maxlen=1000)

    # --- API --------------------------------------------------------------------------------
    def submit(self, key: str, fn, *args, budget_s: float | None = None, label: str = "",
               budget_setting: str | None = None) -> Future:
        """Queue ``fn(*args)`` for ``key``; its Future gives the value or raises the task's
        exception (:class:`BudgetExceeded` past ``budget_s`` CPU seconds, naming
        ``budget_setting``, default the pool's). ``future.cancel()`` drops it, or kills its
        worker if it runs."""
        task = _Task(key, fn, args, budget_s, label, budget_setting)
        task.future.add_done_callback(lambda f: f.cancelled() and self._wake())
        with self._lock:
            if self._closed:
                raise RuntimeError(f"the {self.name} pool is closed")
            self._queues.setdefault(key, deque()).append(task)
            if self._thread is None:
                self._thread = threading.Thread(target=self._loop, name=f"idsice-{self.name}-pool", daemon=True)
                self._thread.start()
        self._wake()
        return task.future

    def run(self, key: str, fn, *args, budget_s: float | None = None, label: str = ""):
        """``submit(...).result()``."""
        return self.submit(key, fn, *args, budget_s=budget_s, label=label).result()

    def processes(self) -> list[int]:
        with self._lock:
            return [w.process.pid for w in self._workers if w.process.pid is not None]

    def close(self) -> None:
        """Cancel every task and stop the workers."""
        with self._lock:
            self._closed = True
            tasks = [t for q in self._queues.values() for t in q] + [w.task for w in self._workers if w.task]
            self._queues.clear()
            workers, self._workers = self._workers, []
        for task in tasks:
            task.future.cancel()
        for worker in workers:
            self._stop_worker(worker)
        self._wake()

    # --- the pool's thread -----------------------------------------------------------------
    def _wake(self) -> None:
        try:
            os.write(self._wake_w, b"x")
        except (BlockingIOError, OSError):
            pass

    def _start_worker(self) -> _Worker:
        parent_end, child_end = multiprocessing.Pipe()
        process = _context().Process(target=_worker_main, args=(child_end, self.nice), name=f"idsice-{self.name}-worker",
                                     daemon=True)
        process.start()
        child_end.close()
        return _Worker(process, parent_end)

    @staticmethod
    def _stop_worker(worker: _Worker) -> None:
        try:
            worker.conn.close()
        except OSError:
            pass
        if worker.process.is_alive():
            worker.process.kill()
        worker.process.join(timeout=5)

    def _next_task(self) -> _Task | None:
        """The next task round robin across keys (a key that has just been served goes last),
        skipping cancelled tasks and keys at their per_key cap."""
        for key in list(self._queues):
            queue = self._queues[key]
            while queue and queue[0].future.cancelled():
                queue.popleft()
                self.stats["dropped"] += 1
            if not queue:
                del self._queues[key]
                continue
            if self.per_key is not None and self._running.get(key, 0) >= self.per_key:
                continue
            task = queue.popleft()
            self._queues.move_to_end(key)
            if not queue:
                del self._queues[key]
            return task
        return None

    def _young(self) -> int:
        """Busy workers whose task has used less than LONG_TASK_CPU_S."""
        young = 0
        for worker in self._workers:
            if worker.task is not None:
                used = _cpu_seconds(worker.process.pid)
                young += used is None or used - worker.cpu_start < LONG_TASK_CPU_S
        return young

    def _poll_timeout(self, busy: list[_Worker]) -> float | None:
        """Seconds until one of the ``busy`` workers may cross a threshold (see POLL_S)."""
        if not busy:
            return None
        waiting = any(self._queues.values())
        timeout = MAX_POLL_S
        for worker in busy:
            used = _cpu_seconds(worker.process.pid)
            if used is None:
                return POLL_S
            used -= worker.cpu_start
            if worker.task.budget_s is not None:
                timeout = min(timeout, worker.task.budget_s - used)
            if waiting and used < LONG_TASK_CPU_S:
                timeout = min(timeout, LONG_TASK_CPU_S - used)
        return max(POLL_S, timeout)

    def _dispatch(self) -> None:
        """Give queued tasks to idle workers: at most ``size`` young tasks at once, and 2 x size tasks."""
        while True:
            busy = sum(w.task is not None for w in self._workers)
            if busy >= 2 * self.size or (busy >= self.size and self._young() >= self.size):
                return
            idle = next((w for w in self._workers if w.task is None), None)
            task = self._next_task()
            if task is None:
                return
            if idle is None:
                idle = self._start_worker()
                self._workers.append(idle)
            try:
                idle.conn.send((task.fn, task.args))
            except Exception as exc:  # noqa: BLE001 - e.g. an argument that does not pickle
                self._outcomes.append((task.future, {"exception": exc}))
                continue
            idle.task = task
            idle.cpu_start = _cpu_seconds(idle.process.pid) or 0.0
            idle.killed_for = None
            self._running[task.key] = self._running.get(task.key, 0) + 1
            self.stats["started"] += 1
            self.started.append((task.key, task.label))

    def _finish(self, worker: _Worker, outcome: tuple | None) -> None:
        """Resolve the worker's task (outcome None: the worker died) and free the worker; a
        worker beyond the pool's size that falls idle is stopped."""
        task, worker.task = worker.task, None
        if outcome is not None and (worker.demoted or (len(self._workers) > self.size and not any(q for q in self._queues.values()))):
            self._workers.remove(worker)
            self._stop_worker(worker)
        self._running[task.key] -= 1
        if not self._running[task.key]:
            del self._running[task.key]
        future = task.future
        if future.cancelled():
            return
        if outcome is None:
            if worker.killed_for == "budget":
                part = task.label or "the evaluation"
                where = cost_field(task.label)
                setting = task.setting or self.budget_setting
                msg = (f"{part} needed more than its CPU-time budget of {task.budget_s:g} s ({setting}, "
                       f"IDSICE_{setting.upper()}) and was stopped"
                       + (f"; its cost grows with {where}: ask for less" if where else ""))
                self._outcomes.append((future, {"exception": BudgetExceeded(msg, parameter=where, setting=setting,
                                                                            budget_s=task.budget_s)}))
            else:
                self.stats["lost"] += 1
                self._outcomes.append((future, {"exception": WorkerLost(
                    f"the {self.name} worker running {task.label or 'a task'} died (exit code {worker.process.exitcode})")}))
            return
        self.stats["done"] += 1
        if outcome[0] == "ok":
            self._outcomes.append((future, {"result": outcome[1]}))
        else:
            exc, parameter = outcome[1], outcome[2]
            if parameter is not None and getattr(exc, "parameter", None) is None:
                exc.parameter = parameter  # IdsiceError's keyword does not survive pickling
            self._outcomes.append((future, {"exception": exc}))

    def _kill(self, worker: _Worker, why: str) -> None:
        if worker.killed_for is None:
            worker.killed_for = why
            self.stats["killed_budget" if why == "budget" else "killed_cancel"] += 1
            try:
                worker.process.kill()
            except (OSError, ValueError):
                pass

    def _set_outcomes(self) -> None:
        """Set the outcomes decided under the lock, now that it is released."""
        with self._lock:
            outcomes, self._outcomes = self._outcomes, []
        for future, outcome in outcomes:
            _resolve(future, **outcome)

    def _loop(self) -> None:
        while True:
            self._set_outcomes()
            with self._lock:
                if self._closed:
                    return
                self._dispatch()
                busy = [w for w in self._workers if w.task is not None]
                timeout = self._poll_timeout(busy)
            self._set_outcomes()
            objects = [self._wake_r, *(w.conn for w in busy), *(w.process.sentinel for w in busy)]
            ready = set(wait_for_ready(objects, timeout=timeout))
            self.stats["wakeups"] += 1
            if self._wake_r in ready:
                try:
                    os.read(self._wake_r, 4096)
                except BlockingIOError:
                    pass
            with self._lock:
                if self._closed:
                    return
                for worker in busy:
                    if worker.conn in ready and worker.killed_for is None:
                        try:
                            outcome = worker.conn.recv()
                        except (EOFError, OSError):
                            outcome = None
                        if outcome is not None:
                            self._finish(worker, outcome)
                            continue
                    if worker.process.sentinel in ready or not worker.process.is_alive():
                        worker.process.join(timeout=1)
                        self._finish(worker, None)
                        self._workers.remove(worker)
                        try:
                            worker.conn.close()
                        except OSError:
                            pass
                        continue
                    task = worker.task
                    if task.future.cancelled():
                        self._kill(worker, "cancel")
                        continue
                    used = _cpu_seconds(worker.process.pid)
                    if used is None:
                        continue
                    if task.budget_s is not None and used - worker.cpu_start > task.budget_s:
                        self._kill(worker, "budget")
                    elif not worker.demoted and used - worker.cpu_start > LONG_TASK_CPU_S:
                        _demote(worker)
