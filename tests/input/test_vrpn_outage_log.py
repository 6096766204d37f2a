"""What an operator reads while a VRPN tracker is away: one warning at the default level,
each retry at debug, one info line when it answers (and a new outage warns again)."""

from __future__ import annotations

import asyncio
import contextlib
import logging
import socket

import pytest

from sparring.server.input.rejects import RejectCounter
from sparring.server.input.vrpn import VrpnTrackerClient
from tests.input import vrpn_server as srv
from tests.input.test_input_vrpn import until

LOGGER = "sparring.server.input.vrpn"


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _lines(caplog: pytest.LogCaptureFixture, level: int) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.name == LOGGER and r.levelno == level]


def test_an_outage_warns_once_retries_at_debug_and_the_reconnect_is_one_info_line(
    caplog: pytest.LogCaptureFixture,
) -> None:
    port = _closed_port()
    name = f"Tracker0@tcp://127.0.0.1:{port}"

    async def main() -> None:
        client = VrpnTrackerClient(
            name, lambda _s: None, RejectCounter(), backoff_initial_s=0.02, backoff_max_s=0.05
        )
        await client.start()
        try:
            await until(lambda: client.connect_failures >= 5)
            assert len(_lines(caplog, logging.WARNING)) == 1
            server = srv.VrpnTestServer("Tracker0")
            await server.start(port)
            await asyncio.wait_for(client.connected.wait(), 5)
            await server.stop()  # a second outage: warned again, once
            await until(lambda: client.connect_failures >= 10)
        finally:
            await client.stop()

    with caplog.at_level(logging.DEBUG, logger=LOGGER):
        asyncio.run(asyncio.wait_for(main(), 30))
    warnings = _lines(caplog, logging.WARNING)
    assert len(warnings) == 2, warnings
    assert warnings[0].startswith(f"VRPN {name} unreachable: ")
    assert "retrying every 0.02 to 0.05 s" in warnings[0]
    retries = [m for m in _lines(caplog, logging.DEBUG) if "still unreachable" in m]
    assert len(retries) >= 8
    assert _lines(caplog, logging.INFO).count(f"VRPN {name} connected") == 1


def test_stop_ends_the_client_even_if_a_connect_swallows_the_cancellation() -> None:
    """Python 3.11's wait_for returns the inner result when the cancel and the result meet:
    the attempt then looks like a plain failure, and the client must still stop."""
    attempts = []

    async def swallowing_attempt() -> bool:
        attempts.append(1)
        with contextlib.suppress(asyncio.CancelledError):  # as wait_for does at that moment
            await asyncio.sleep(10)
        return False

    async def main() -> bool:
        url = f"Tracker0@tcp://127.0.0.1:{_closed_port()}"
        client = VrpnTrackerClient(url, lambda _s: None, RejectCounter(), backoff_initial_s=5.0)
        client._connect_once = swallowing_attempt  # type: ignore[method-assign]
        await client.start()
        task = client._task
        assert task is not None
        await until(lambda: bool(attempts))
        stopping = asyncio.create_task(client.stop())
        await asyncio.wait([stopping], timeout=2.0)  # waits without cancelling anything
        return stopping.done() and task.done()

    assert asyncio.run(main()), "the client was still running after stop()"
    assert attempts == [1]
