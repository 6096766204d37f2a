"""Viewers that stop reading: the stream skips frames for them instead of queueing them,
drops them once stalled, and never lets them hold the server (or its shutdown)."""

from __future__ import annotations

import base64
import itertools
import os
import socket
import struct
import time
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager

import httpx
import pytest
from websockets.sync.client import connect

from sparring.bench.live import Live, running
from sparring.protocol import frame as wire
from sparring.server.output import sockets


@contextmanager
def raw_viewer(port: int) -> Iterator[socket.socket]:
    """A stream WebSocket on a plain socket with a tiny receive buffer, reading nothing."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.connect(("127.0.0.1", port))
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall(
        f"GET /ws/stream HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
        f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
        .encode()
    )  # fmt: skip
    head = b""
    while b"\r\n\r\n" not in head:
        head += sock.recv(1)
    assert head.startswith(b"HTTP/1.1 101")
    try:
        yield sock
    finally:
        sock.close()


def _exactly(sock: socket.socket, n: int) -> bytes:
    out = b""
    while len(out) < n:
        chunk = sock.recv(n - len(out))
        assert chunk, "the server closed the stream"
        out += chunk
    return out


def read_message(sock: socket.socket) -> tuple[int, bytes]:
    """One unmasked server-to-client WebSocket frame: (opcode, payload)."""
    b0, b1 = _exactly(sock, 2)
    n = b1 & 0x7F
    if n == 126:
        (n,) = struct.unpack(">H", _exactly(sock, 2))
    elif n == 127:
        (n,) = struct.unpack(">Q", _exactly(sock, 8))
    return b0 & 0x0F, _exactly(sock, n)


def _frame_ids(sock: socket.socket, n: int) -> list[int]:
    ids = []
    while len(ids) < n:
        opcode, payload = read_message(sock)
        if opcode == 2:
            ids.append(wire.decode_frame(payload).frame_id)
    return ids


def _health(live: Live) -> dict:
    return httpx.get(f"http://127.0.0.1:{live.http_port}/api/health").json()  # type: ignore[no-any-return]


def test_a_stalled_viewer_gets_the_newest_frame_not_a_backlog() -> None:
    with running() as live, raw_viewer(live.http_port) as stalled:
        url = f"ws://127.0.0.1:{live.http_port}/ws/stream"
        with connect(url) as calm:
            time.sleep(3.0)  # ~180 ticks while the stalled viewer reads nothing
            health = _health(live)
            slots = health["stream_slots"]
            assert slots["frames_skipped"] > 0  # its slot dropped old frames
            assert slots["frames_held"] <= health["stream_clients"] == 2
            ids = _frame_ids(stalled, 150)
            gaps = [b - a for a, b in itertools.pairwise(ids)]
            assert min(gaps) >= 1
            assert max(gaps) > 30  # it jumped to the newest frame instead of a 3 s backlog
            calm_ids = [
                wire.decode_frame(m).frame_id
                for m in (calm.recv(timeout=5) for _ in range(30))
                if isinstance(m, bytes)
            ]
            assert len(calm_ids) >= 25 and calm_ids == sorted(calm_ids)


def test_a_viewer_stalled_for_good_is_dropped(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sockets, "STALLED_AFTER_S", 1.0)
    with running() as live, raw_viewer(live.http_port):
        end = time.monotonic() + 20
        while _health(live)["rejected"].get("viewer", {}).get("stalled", 0) == 0:
            assert time.monotonic() < end, "the stalled viewer was never dropped"
            time.sleep(0.2)
        assert _health(live)["stream_clients"] == 0


def test_a_stalled_viewer_does_not_hold_the_server_shutdown() -> None:
    # running() asserts that the server's thread ends within 10 s of the shutdown request;
    # uvicorn waits for every connection, and closing one flushes first, so without the
    # abort a peer that reads nothing would hold it forever. The viewer stays open until
    # after the server has stopped.
    with ExitStack() as outer:
        server = running()
        live = server.__enter__()
        outer.enter_context(raw_viewer(live.http_port))
        try:
            time.sleep(2.0)
            assert _health(live)["stream_slots"]["frames_skipped"] > 0
        finally:
            server.__exit__(None, None, None)
