"""The planning worker runs one job at a time, an order's plan before queued background work,
in the planning thread (a planner given) and in the planning process."""

from __future__ import annotations

import threading
import time
from concurrent.futures import CancelledError

import numpy as np
import pytest

from sparring.bench.live import planner
from sparring.server import config
from sparring.server.behaviour.planning import PlanningWorker
from sparring.server.behaviour.strike import PlanRequest

CFG = config.load(None, {"record_dir": ""}, environ={})


def _sleep_then(tag: str, seconds: float) -> str:
    time.sleep(seconds)
    return tag


class _Recorder:
    """A planner stand-in whose plans say which order they were."""

    def __init__(self, log: list[str]) -> None:
        self.log = log

    def plan(self, order: str, *_args: object) -> str:
        self.log.append(order)
        return order


def test_an_order_overtakes_queued_background_jobs_in_the_thread() -> None:
    log: list[str] = []
    started, gate = threading.Event(), threading.Event()
    worker = PlanningWorker(CFG, planner=_Recorder(log))  # type: ignore[arg-type]
    try:
        first = worker.call(lambda: (started.set(), gate.wait(10), log.append("running")))
        assert started.wait(10)  # running: the rest queue behind it
        later = [worker.call(log.append, f"body {k}") for k in range(3)]
        pose = (np.zeros(3), np.zeros((1, 4)))
        job = PlanRequest("plan", None, "punch-left", np.zeros(3), pose)  # type: ignore[arg-type]
        order = worker.submit(job)
        gate.set()
        assert order.result(10) == "punch-left"
        for f in [first, *later]:
            f.result(10)
    finally:
        worker.shutdown()
    assert log == ["running", "punch-left", "body 0", "body 1", "body 2"]


def test_in_the_process_an_order_waits_only_for_the_job_running() -> None:
    worker = PlanningWorker(CFG)
    try:
        worker.call(_sleep_then, "warm", 0.0).result(120)  # the process is up
        slow = [worker.call(_sleep_then, f"body {k}", 0.5) for k in range(4)]
        time.sleep(0.1)  # body 0 is running
        t0 = time.monotonic()
        first = worker.call(_sleep_then, "first", 0.0)  # background: after the bodies
        urgent = worker._queued(0, _sleep_then, "order", 0.0)
        assert urgent.result(30) == "order"
        waited = time.monotonic() - t0
        assert not first.done() and not slow[-1].done()
        assert waited < 0.9, waited  # body 0's rest, not the four bodies' 2 s
        assert first.result(30) == "first"
    finally:
        worker.shutdown()


def test_queued_jobs_are_cancelled_at_shutdown() -> None:
    gate = threading.Event()
    worker = PlanningWorker(CFG, planner=planner())
    running = worker.call(gate.wait, 10)
    queued = worker.call(time.sleep, 0)
    time.sleep(0.05)
    threading.Timer(0.2, gate.set).start()
    worker.shutdown()
    assert queued.cancelled()
    with pytest.raises(CancelledError):
        queued.result(1)
    assert running.result(5) is True
