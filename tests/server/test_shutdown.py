"""`sparring serve` stops quietly: Ctrl-C (SIGINT to the whole process group, as a
terminal sends it) and SIGTERM (to the server alone, as `kill` or a service manager
sends it) both end it with exit 0, no traceback and no leaked semaphores, the planning
process gone, with and without a viewer connected.

The time bound asserted is a correctness bound (a shutdown that hangs on a job or a
connection); the figures measured here are printed for the report.
"""

from __future__ import annotations

import asyncio
import os
import signal
import socket
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

import pytest
import websockets

from tests.server.serve_process import Ended, Serving, serving


def _children(pid: int) -> set[int]:
    """The live child processes of ``pid`` (the planning process, the resource tracker)."""
    found = set()
    for task in os.listdir(f"/proc/{pid}/task"):
        with open(f"/proc/{pid}/task/{task}/children") as fh:
            found |= {int(c) for c in fh.read().split()}
    return found


def _assert_quiet(ended: Ended, children: set[int], bound_s: float) -> None:
    assert ended.code == 0, ended
    assert "Traceback" not in ended.stderr and "leaked" not in ended.stderr, ended.stderr
    assert "Error" not in ended.stderr, ended.stderr
    assert ended.seconds < bound_s, ended
    time.sleep(0.2)  # the resource tracker exits once its last client has
    alive = {c for c in children if os.path.exists(f"/proc/{c}") and _state(c) != "Z"}
    assert not alive, f"processes left behind: {alive}"


def _state(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return "gone"


@contextmanager
def _viewer(port: int) -> Iterator[list[int]]:
    """A WebSocket viewer reading the stream in a thread; yields the frame count so far."""
    count = [0]
    ready = threading.Event()

    async def read() -> None:
        async with websockets.connect(f"ws://127.0.0.1:{port}/ws/stream") as ws:
            ready.set()
            async for _message in ws:
                count[0] += 1

    def run() -> None:
        try:
            asyncio.run(read())
        except websockets.ConnectionClosed:
            pass
        finally:
            ready.set()

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    assert ready.wait(10)
    time.sleep(0.3)
    yield count
    thread.join(10)


SIGNALS = [("SIGINT", True), ("SIGTERM", False)]


@pytest.mark.parametrize(("name", "group"), SIGNALS)
def test_a_signal_stops_the_server_quietly(name: str, group: bool) -> None:
    with serving() as server:
        children = _children(server.process.pid)
        assert children, "no planning process was started"
        ended = server.signal(getattr(signal, name), group=group)
    print(f"{name} to an idle server: exit {ended.code} in {ended.seconds:.2f} s")
    _assert_quiet(ended, children, bound_s=5.0)


@pytest.mark.parametrize(("name", "group"), SIGNALS)
def test_a_signal_stops_the_server_quietly_with_a_viewer_connected(name: str, group: bool) -> None:
    with serving() as server, _viewer(server.http_port) as frames:
        children = _children(server.process.pid)
        seen = frames[0]
        ended = server.signal(getattr(signal, name), group=group)
    assert seen > 5, "the viewer got no frames before the signal"
    print(f"{name} with a viewer: exit {ended.code} in {ended.seconds:.2f} s")
    _assert_quiet(ended, children, bound_s=5.0)


def test_ctrl_c_while_the_planning_process_starts_is_quiet() -> None:
    with serving(planner_ready=False) as server:
        ended = server.signal(signal.SIGINT, group=True)
    print(f"SIGINT while warming up: exit {ended.code} in {ended.seconds:.2f} s")
    assert ended.code == 0 and "Traceback" not in ended.stderr, ended.stderr


def test_an_unreachable_vrpn_host_is_reported_once_then_retried_quietly() -> None:
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with serving("--vrpn", f"Tracker0@tcp://127.0.0.1:{port}") as server:
        _wait_for_retries(server)
        ended = server.signal(signal.SIGTERM)
    lines = [line for line in ended.stderr.splitlines() if "VRPN" in line]
    assert len(lines) == 1, ended.stderr
    assert "WARNING" in lines[0] and f"Tracker0@tcp://127.0.0.1:{port} unreachable" in lines[0]
    assert "retrying every" in lines[0]
    assert ended.code == 0


def _wait_for_retries(server: Serving) -> None:
    """Long enough for a few attempts (0.5, 1, 2 s back-off)."""
    end = time.monotonic() + 20
    while "unreachable" not in server.stderr():
        assert time.monotonic() < end, "no warning about the VRPN host"
        time.sleep(0.1)
    time.sleep(2.0)
