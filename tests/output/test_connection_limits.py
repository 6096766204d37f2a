"""Idle connections cannot lock everyone out: the fd budget, eviction, refusal, timeouts.

The issue's reproduction, scaled down: ``sparring serve`` runs with RLIMIT_NOFILE at 256
and is sent more idle TCP connections than that. It must keep answering, keep
streaming, count what it closed, and not flood stderr. The cap's other cases run on
an in-process server with a tiny ``max_connections``.
"""

from __future__ import annotations

import os
import resource
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import ExitStack
from pathlib import Path
from typing import Any, TypeVar

import httpx
import pytest
from websockets.sync.client import connect

from sparring.bench.live import Remote, running, subprocess_server

FD_LIMIT = 256
IDLE = 320  # more connections than the server has descriptors
STDERR_MAX_BYTES = 20_000  # a few rate-limited lines, never a traceback per attempt
T = TypeVar("T")


def _low_fd_limit() -> None:
    resource.setrlimit(resource.RLIMIT_NOFILE, (FD_LIMIT, FD_LIMIT))


def _idle(port: int, n: int, stack: ExitStack) -> list[socket.socket]:
    """``n`` TCP connections that send nothing."""
    out = []
    for _ in range(n):
        s = stack.enter_context(socket.create_connection(("127.0.0.1", port), timeout=5))
        out.append(s)
    return out


def _closed(s: socket.socket) -> bool:
    """Whether the server closed ``s`` (after a reply, if it sent one) within 5 s."""
    try:
        while s.recv(4096):
            pass
    except ConnectionResetError:
        pass
    except TimeoutError:
        return False
    return True


def _connections(port: int) -> dict[str, Any]:
    out: dict[str, Any] = httpx.get(f"http://127.0.0.1:{port}/api/health").json()["connections"]
    return out


def _eventually(read: Callable[[], T], timeout_s: float = 5.0) -> T:
    """``read()`` once it stops failing (a connection just closed may still hold its place)."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return read()
        except (httpx.HTTPError, ValueError):
            if time.monotonic() > deadline:
                raise
            time.sleep(0.05)


@pytest.fixture
def remote(tmp_path: Path) -> Iterator[tuple[Remote, Path]]:
    err = tmp_path / "stderr.txt"
    # A head timeout far longer than the test: only the cap can keep the server reachable.
    slow = {"SPARRING_HEADER_TIMEOUT_S": "600"}
    with (
        err.open("wb") as fh,
        subprocess_server(env=slow, preexec_fn=_low_fd_limit, stderr=fh) as r,
    ):
        yield r, err


def test_idle_connections_over_the_fd_limit_do_not_lock_out_viewers_or_the_api(
    remote: tuple[Remote, Path],
) -> None:
    r, err = remote
    limit = _connections(r.http_port)
    assert limit["fd_limit"] == FD_LIMIT and 0 < limit["max"] < FD_LIMIT - 100
    with ExitStack() as stack:
        _idle(r.http_port, IDLE, stack)
        state = httpx.get(f"http://127.0.0.1:{r.http_port}/api/state", timeout=5)
        assert state.status_code == 200 and state.json()["fighters"]
        with connect(f"ws://127.0.0.1:{r.http_port}/ws/stream", open_timeout=5) as ws:
            got = [ws.recv(timeout=5) for _ in range(10)]
        assert sum(isinstance(m, bytes) for m in got) >= 5  # frames, after the hello
        health = _connections(r.http_port)
        assert health["evicted"] + health["refused"] >= IDLE - limit["max"]
        assert health["open"] <= health["max"] and health["header_timeouts"] == 0
    assert r.process.poll() is None
    assert err.stat().st_size < STDERR_MAX_BYTES, err.read_text()[-3000:]


def test_a_cap_above_the_safe_value_is_refused_at_start_in_one_line() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "sparring.server.cli", "serve", "--http-port", "0",
         "--osc-port", "0", "--dtrack-port", "0", "--record-dir", ""],
        env={**os.environ, "SPARRING_MAX_CONNECTIONS": "100000"},
        preexec_fn=_low_fd_limit, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "max_connections 100000" in lines[0] and f"is {FD_LIMIT}" in lines[0]


def test_at_the_cap_the_longest_idle_connection_makes_room() -> None:
    with running(max_connections=3) as live, ExitStack() as stack:
        first, *_ = _idle(live.http_port, 3, stack)
        state = httpx.get(f"http://127.0.0.1:{live.http_port}/api/state", timeout=5)
        assert state.status_code == 200
        assert _closed(first)
        assert _connections(live.http_port)["evicted"] >= 1


def test_at_the_cap_with_every_connection_busy_a_new_one_is_refused_with_503() -> None:
    url = "ws://127.0.0.1:{}/ws/stream"
    with running(max_connections=2) as live, ExitStack() as stack:
        for _ in range(2):
            ws = stack.enter_context(connect(url.format(live.http_port), open_timeout=5))
            ws.recv(timeout=5)  # the hello: this one is busy streaming
        with socket.create_connection(("127.0.0.1", live.http_port), timeout=5) as extra:
            assert extra.recv(4096).startswith(b"HTTP/1.1 503 ")
            assert _closed(extra)
        stack.close()
        assert _eventually(lambda: _connections(live.http_port))["refused"] == 1


def test_a_connection_that_sends_no_complete_request_head_is_closed_in_time() -> None:
    with running(header_timeout_s=0.5) as live:
        with socket.create_connection(("127.0.0.1", live.http_port), timeout=5) as slow:
            slow.sendall(b"GET /api/state HTTP/1.1\r\nHost: 127.0.0.1\r\n")  # never finished
            assert _closed(slow)  # by the server, well before our 5 s timeout
        with socket.create_connection(("127.0.0.1", live.http_port), timeout=5) as silent:
            assert _closed(silent)
        assert _connections(live.http_port)["header_timeouts"] == 2


def test_a_kept_alive_connection_is_closed_after_keep_alive_s() -> None:
    with running(keep_alive_s=1) as live:
        with socket.create_connection(("127.0.0.1", live.http_port), timeout=5) as s:
            s.sendall(b"GET /api/state HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
            reply = s.recv(65536)
            assert reply.startswith(b"HTTP/1.1 200 ")
            assert _closed(s)
        assert _connections(live.http_port)["header_timeouts"] == 0
