"""New connections are read a few per tick: real sockets on loopback, the pacer alone and in
a server that a hundred viewers join at once."""

from __future__ import annotations

import asyncio
import socket
import time

import httpx
import pytest

from sparring.bench import soak
from sparring.bench.live import subprocess_server, wait_warm
from sparring.server.output.pacing import HandshakePacer


class Recorder(asyncio.Protocol):
    """Counts what each connection read; every connection is held by ``pacer``."""

    def __init__(self, pacer: HandshakePacer, got: list[bytes]) -> None:
        self.pacer, self.got = pacer, got

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        assert isinstance(transport, asyncio.Transport)
        self.pacer.hold(transport)

    def data_received(self, data: bytes) -> None:
        self.got.append(data)


async def _settle() -> None:
    for _ in range(20):  # enough loop turns for every readable socket to be read
        await asyncio.sleep(0.005)


async def _paced_reads(per_tick: int, clients: int) -> tuple[list[int], HandshakePacer]:
    """How many connections had been read after 0, 1, 2, ... releases."""
    pacer, got = HandshakePacer(per_tick), []
    loop = asyncio.get_running_loop()
    server = await loop.create_server(lambda: Recorder(pacer, got), "127.0.0.1", 0)
    port = server.sockets[0].getsockname()[1]
    socks = [socket.create_connection(("127.0.0.1", port)) for _ in range(clients)]
    for i, s in enumerate(socks):
        s.sendall(b"hello %d" % i)
    counts = []
    try:
        await _settle()
        counts.append(len(got))
        while len(counts) < 5:
            pacer.release()
            await _settle()
            counts.append(len(got))
    finally:
        for s in socks:
            s.close()
        server.close()
    return counts, pacer


def test_at_most_per_tick_new_connections_are_read_between_two_ticks() -> None:
    counts, pacer = asyncio.run(_paced_reads(per_tick=2, clients=7))
    assert counts == [2, 4, 6, 7, 7]
    assert pacer.stats.paced == 5 and pacer.waiting == 0 and pacer.stats.waiting_max == 5


def test_a_few_connections_are_read_at_once_without_waiting_for_a_tick() -> None:
    counts, pacer = asyncio.run(_paced_reads(per_tick=8, clients=3))
    assert counts[0] == 3 and pacer.stats.paced == 0


async def _closed_while_waiting() -> HandshakePacer:
    pacer, got = HandshakePacer(1), []
    loop = asyncio.get_running_loop()
    server = await loop.create_server(lambda: Recorder(pacer, got), "127.0.0.1", 0)
    port = server.sockets[0].getsockname()[1]
    first = socket.create_connection(("127.0.0.1", port))
    second = socket.create_connection(("127.0.0.1", port))
    third = socket.create_connection(("127.0.0.1", port))
    await _settle()
    assert pacer.waiting == 2
    # The guard closing an idle one (eviction) while it waits: the next one takes its turn.
    pacer._waiting[0].close()
    await _settle()
    pacer.release()
    third.sendall(b"third")
    await _settle()
    for s in (first, second, third):
        s.close()
    server.close()
    assert got == [b"third"]
    return pacer


def test_a_connection_closed_while_waiting_is_dropped_and_counted() -> None:
    pacer = asyncio.run(_closed_while_waiting())
    assert pacer.stats.dropped == 1 and pacer.waiting == 0


def test_per_tick_below_one_is_refused() -> None:
    with pytest.raises(ValueError, match="per_tick"):
        HandshakePacer(0)


async def _storm(port: int, viewers: int) -> int:
    tally, stop = soak.Tally(), asyncio.Event()
    tasks = [asyncio.create_task(soak._viewer(port, None, stop, tally)) for _ in range(viewers)]
    until = time.monotonic() + 20.0
    while tally.connected < viewers and time.monotonic() < until:
        await asyncio.sleep(0.01)
    stop.set()
    await asyncio.gather(*tasks)
    return tally.connected


def test_a_hundred_viewers_joining_at_once_are_paced_and_all_get_frames() -> None:
    with subprocess_server() as live:
        wait_warm(live.http_port)
        assert asyncio.run(_storm(live.http_port, 100)) == 100
        url = f"http://127.0.0.1:{live.http_port}/api/health"
        pacing = httpx.get(url).json()["connections"]["pacing"]
    assert pacing["paced"] > 0 and pacing["waiting_max"] >= pacing["per_tick"]
    assert pacing["waiting"] == 0  # every one let in
