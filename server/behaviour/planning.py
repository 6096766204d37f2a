"""Where strike planning runs: a process of its own, a thread, or (for replays) inline.

A planner in a process of its own (the paper also searched in a separate process)
never takes the interpreter lock from the tick: a 5 ms plan in a thread of the server
process becomes 10-15 ms of wall time under the lock's 5 ms switch interval, and
delays the tick's wake-ups. The process is started with ``spawn`` (a fork of a
process with running threads can deadlock) and builds its own planner from the
configuration, so only ``PlanRequest`` and ``StrikePlan`` values cross the pipe.
It never sees SIGINT or SIGTERM (a Ctrl-C reaches the whole process group): the
server stops it, within ``STOP_S``.

Jobs run one at a time, most urgent first (``URGENCY``): an order's plan overtakes the
start's warm-up plans and body builds still queued (FIFO, an order given in the first
seconds waited behind a dozen of them: 0.1-1.2 s), so it waits at most for the job running.
"""

from __future__ import annotations

import atexit
import dataclasses
import itertools
import multiprocessing
import os
import queue
import sys
import threading
import time
from collections.abc import Callable
from concurrent.futures import (
    BrokenExecutor,
    Executor,
    Future,
    ProcessPoolExecutor,
    ThreadPoolExecutor,
)
from typing import Any, TypeVar, cast

from sparring.server import config, stopping
from sparring.server.behaviour.strike import Planner, PlanRequest, StrikePlan, make_planner

T = TypeVar("T")
_PLANNER: Planner | None = None  # the planner of this process, when it is a planning process
STOP_S = 0.5  # a planning process still busy this long after the stop is killed
#: Which jobs go first (lower first): a strike ordered or swapped mid-strike, then the
#: start's warm-ups and defence tables, then anything else (``call``: body builds).
URGENCY = {"plan": 0, "replan": 0, "warm_up": 1, "defences": 1}
BACKGROUND = 2
_Job = tuple[Callable[..., Any], tuple[Any, ...], "Future[Any]"]


def _start_process(cfg_values: dict[str, Any], parent_pid: int) -> None:
    global _PLANNER
    stopping.ignore()
    atexit.register(_exit_at_once)
    threading.Thread(target=_exit_with_parent, args=(parent_pid,), daemon=True).start()
    _PLANNER = make_planner(config.load(None, cfg_values, environ={}))


def _exit_at_once() -> None:
    """The planning process's last step: skip the interpreter's teardown of the planner.

    Freeing the database and caches object by object took 0.5-1 s of a loaded machine,
    which held the server's exit; the process has nothing else to release (its parent
    owns the queues and their semaphores), so once its output is flushed it just ends.
    """
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def _exit_with_parent(parent_pid: int) -> None:
    """A server killed with -9 cannot stop its planning process: it stops itself."""
    while os.getppid() == parent_pid:
        time.sleep(0.5)
    os._exit(0)


def _run_in_process(request: PlanRequest) -> object:
    assert _PLANNER is not None, "the planning process has no planner"
    return request.run(_PLANNER)


class PlanningWorker:
    """Runs ``PlanRequest`` jobs one at a time, off the tick."""

    def __init__(self, cfg: config.Config, planner: Planner | None = None) -> None:
        """``planner``: plan in a thread of this process with it; None: in a planning process."""
        self._planner = planner
        self._executor: Executor
        if planner is None:
            values = {**dataclasses.asdict(cfg), "record_dir": ""}
            self._executor = ProcessPoolExecutor(
                max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                initializer=_start_process, initargs=(values, os.getpid()),
            )  # fmt: skip
        else:
            self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="strike-planner")
        self._queue: queue.PriorityQueue[tuple[int, int, _Job | None]] = queue.PriorityQueue()
        self._order = itertools.count()
        self._broken: BrokenExecutor | None = None
        self._feeder = threading.Thread(target=self._feed, name="planning-feeder", daemon=True)
        self._feeder.start()

    def submit(self, request: PlanRequest) -> Future[StrikePlan]:
        # A warm-up job's future holds None; every other job's holds its StrikePlan.
        urgency = URGENCY.get(request.kind, BACKGROUND)
        if self._planner is None:
            return cast("Future[StrikePlan]", self._queued(urgency, _run_in_process, request))
        return cast("Future[StrikePlan]", self._queued(urgency, request.run, self._planner))

    def call(self, fn: Callable[..., T], *args: Any) -> Future[T]:
        """``fn(*args)`` in the worker, after the jobs already queued and any plan ordered
        meanwhile (slow builds that must not take the interpreter lock from the tick); for
        the planning process, ``fn`` is a module-level function and its arguments pickle."""
        return self._queued(BACKGROUND, fn, *args)

    def _queued(self, urgency: int, fn: Callable[..., T], *args: Any) -> Future[T]:
        """A future for ``fn(*args)`` run in its turn; raises at once once the worker broke
        (its process died), as the executor itself would."""
        if self._broken is not None:
            raise self._broken
        mine: Future[T] = Future()
        self._queue.put((urgency, next(self._order), (fn, args, mine)))
        return mine

    def _feed(self) -> None:
        """(feeder thread) Hand the executor one job at a time, the most urgent first."""
        while True:
            job = self._queue.get()[2]
            if job is None:
                return
            fn, args, mine = job
            if not mine.set_running_or_notify_cancel():
                continue
            try:
                mine.set_result(self._run(fn, *args).result())
            except BaseException as exc:  # handed to whoever waits on the job
                if isinstance(exc, BrokenExecutor):
                    self._broken = exc
                mine.set_exception(exc)

    def _run(self, fn: Callable[..., T], *args: Any) -> Future[T]:
        if self._planner is None:
            with stopping.blocked():  # the first submit spawns the process: it inherits this
                return self._executor.submit(fn, *args)
        return self._executor.submit(fn, *args)

    def shutdown(self) -> None:
        """Stop: queued jobs cancelled, the running one given ``STOP_S``, the process gone."""
        while True:
            try:
                job = self._queue.get_nowait()[2]
            except queue.Empty:
                break
            if job is not None:
                job[2].cancel()
        self._queue.put((-1, -1, None))
        # The executor forgets its processes on shutdown; a long job (the start's warm-up)
        # would hold the exit until it ends, so the process is joined here, then killed.
        processes = list((getattr(self._executor, "_processes", None) or {}).values())
        self._executor.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.join(STOP_S)
            if process.is_alive():
                process.kill()
                process.join(STOP_S)
        self._feeder.join(STOP_S)
        _forget_wakeup(self._executor)


def _forget_wakeup(executor: Executor) -> None:
    """Python 3.11's exit hook wakes every process pool's manager thread through a pipe that
    a pool broken by our kill has already closed, and prints an EBADF traceback at exit
    (fixed in 3.12): once the manager thread is done, take this pool off that list."""
    thread = getattr(executor, "_executor_manager_thread", None)
    if thread is not None:
        thread.join(STOP_S)
        if thread.is_alive():
            return
    from concurrent.futures import process as cf_process

    wakeups = getattr(cf_process, "_threads_wakeups", None)
    if isinstance(wakeups, dict) and thread is not None:
        wakeups.pop(thread, None)


def run_now(planner: Planner, request: PlanRequest) -> Future[StrikePlan]:
    """The job done at once, as a finished future (replays and tests: no thread timing)."""
    future: Future[StrikePlan] = Future()
    try:
        future.set_result(cast(StrikePlan, request.run(planner)))
    except Exception as exc:  # the live run saw the same failure
        future.set_exception(exc)
    return future
