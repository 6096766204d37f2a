"""VRPN: golden wire bytes, arbitrary bytes, and the asyncio client against a real-TCP test
server (tests/input/vrpn_server.py) that also misbehaves on request."""

from __future__ import annotations

import asyncio
import contextlib
import struct
import time
from collections.abc import Callable, Coroutine
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sparring.server.input import vrpn_wire as wire
from sparring.server.input.rejects import RejectCounter
from sparring.server.input.samples import PoseSample
from sparring.server.input.vrpn import VrpnTrackerClient, client_greeting
from tests.input import vrpn_server as srv

# Pos_Quat from sender 5, type 9, at 1 s 2 us: sensor 0, position (1, 2, 3), quaternion (0 0 0 1)
GOLDEN_POS_QUAT = bytes.fromhex(
    "00000058" "00000001" "00000002" "00000005" "00000009" "00000000"  # len 24+64, sec, usec, ...
    "00000000" "00000000"  # sensor, padding
    "3ff0000000000000" "4000000000000000" "4008000000000000"
    "0000000000000000" "0000000000000000" "0000000000000000" "3ff0000000000000"
)  # fmt: skip
# Sender description naming id 5 "Head0": len 24+4+6 = 34, payload padded to 16
GOLDEN_SENDER = bytes.fromhex(
    "00000022" "00000000" "00000000" "00000005" "ffffffff" "00000000"
    "00000006" "4865616430" "00" "000000000000"
)  # fmt: skip
GOLDEN_COOKIE = b"vrpn: ver. 07.35  0\0\0\0\0\0"


def test_golden_cookie_and_messages() -> None:
    assert wire.cookie() == GOLDEN_COOKIE == srv.COOKIE
    assert wire.check_cookie(GOLDEN_COOKIE) == 35
    assert wire.pack_message(
        9, 5, wire.pos_quat_payload(0, (1, 2, 3), (0, 0, 0, 1)), sec=1, usec=2
    ) == (GOLDEN_POS_QUAT)
    assert srv.pos_quat(0, (1, 2, 3), (0, 0, 0, 1), sec=1, usec=2) == GOLDEN_POS_QUAT
    assert wire.pack_message(-1, 5, wire.description_payload("Head0")) == GOLDEN_SENDER
    header = wire.parse_header(GOLDEN_POS_QUAT[:24])
    assert (header.length, header.sender, header.type, header.payload_len, header.body_len) == (
        88,
        5,
        9,
        64,
        64,
    )
    assert header.time_s == pytest.approx(1.000002)
    assert wire.parse_pos_quat(GOLDEN_POS_QUAT[24:]) == (0, (1.0, 2.0, 3.0), (0.0, 0.0, 0.0, 1.0))
    sender_header = wire.parse_header(GOLDEN_SENDER[:24])
    assert (sender_header.payload_len, sender_header.body_len) == (10, 16)
    assert wire.parse_description(sender_header, GOLDEN_SENDER[24:34]) == (5, "Head0")


@pytest.mark.parametrize(
    ("data", "reason"),
    [
        (b"vrpn: ver. 08.00  0".ljust(24, b"\0"), "major-version"),
        (b"vrpn: ver. 06.35  0".ljust(24, b"\0"), "major-version"),
        (b"vrpm: ver. 07.35  0".ljust(24, b"\0"), "bad-cookie"),
        (b"vrpn: ver. 07.35  7".ljust(24, b"\0"), "bad-cookie"),
        (b"vrpn: ver. 07.35  0", "bad-cookie"),
        (b"HTTP/1.1 200 OK\r\n\r\n".ljust(24, b"\0"), "bad-cookie"),
    ],
)
def test_bad_cookies(data: bytes, reason: str) -> None:
    with pytest.raises(wire.ParseError) as info:
        wire.check_cookie(data)
    assert info.value.reason == reason


def test_other_minor_versions_are_accepted() -> None:
    assert wire.check_cookie(b"vrpn: ver. 07.22  0".ljust(24, b"\0")) == 22


@pytest.mark.parametrize(
    ("length", "reason"), [(0, "bad-length"), (23, "bad-length"), (24 + 64001, "bad-length")]
)
def test_impossible_lengths(length: int, reason: str) -> None:
    with pytest.raises(wire.ParseError) as info:
        wire.parse_header(struct.pack(">IIIiiI", length, 0, 0, 0, 0, 0))
    assert info.value.reason == reason


@pytest.mark.parametrize(
    ("url", "expected"),
    [
        ("Head0@tcp://tracker.local:3883", wire.VrpnAddress("Head0", "tracker.local", 3883)),
        ("Head0@tcp://127.0.0.1", wire.VrpnAddress("Head0", "127.0.0.1", 3883)),
        ("Tracker0@localhost:4000", wire.VrpnAddress("Tracker0", "localhost", 4000)),
        ("Head0@x-vrpn://host", wire.VrpnAddress("Head0", "host", 3883)),
        ("DTrack@tcp://[::1]:3883", wire.VrpnAddress("DTrack", "::1", 3883)),
    ],
)
def test_url_forms(url: str, expected: wire.VrpnAddress) -> None:
    assert wire.parse_url(url) == expected


@pytest.mark.parametrize(
    "url", ["Head0", "@host", "Head0@", "Head0@udp://host", "Head0@host:99999", "Head0@host:x"]
)
def test_bad_urls(url: str) -> None:
    with pytest.raises(ValueError):
        wire.parse_url(url)


@given(st.binary(max_size=200))
def test_arbitrary_bytes_raise_only_parse_error(data: bytes) -> None:
    for call in (
        lambda: wire.check_cookie(data),
        lambda: wire.parse_header(data),
        lambda: wire.parse_pos_quat(data),
        lambda: wire.parse_description(wire.Header(24 + len(data), 0, 0, 3, -2, 0), data),
    ):
        with contextlib.suppress(wire.ParseError):
            call()


def test_client_greeting_names_device_and_types() -> None:
    greeting = client_greeting("Head0", 10.5)
    names, index = [], 0
    while index < len(greeting):
        header = wire.parse_header(greeting[index : index + 24])
        body = greeting[index + 24 : index + 24 + header.payload_len]
        names.append((header.type, *wire.parse_description(header, body)))
        assert (header.sec, header.usec) == (10, 500000)
        index += 24 + header.body_len
    assert (-1, 1, "Head0") in names
    assert (-2, 6, "vrpn_Tracker Pos_Quat") in names


# ---------------------------------------------------------------- client against the server


class Harness:
    def __init__(self, server: srv.VrpnTestServer, port: int, **kwargs: Any) -> None:
        self.samples: list[PoseSample] = []
        self.rejects = RejectCounter()
        options: dict[str, Any] = {"backoff_initial_s": 0.05, "backoff_max_s": 0.2, **kwargs}
        self.client = VrpnTrackerClient(
            f"Head0@tcp://127.0.0.1:{port}", self.samples.append, self.rejects, **options
        )
        self.server = server


async def until(predicate: Callable[[], bool], timeout_s: float = 5.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        await asyncio.sleep(0.01)


def run(test: Callable[[Harness], Coroutine[Any, Any, None]], **kwargs: Any) -> None:
    async def main() -> None:
        server_options = {k: kwargs.pop(k) for k in ("cookie", "send_greeting") if k in kwargs}
        server = srv.VrpnTestServer(**server_options)
        port = await server.start()
        harness = Harness(server, port, **kwargs)
        await harness.client.start()
        try:
            await test(harness)
        finally:
            await harness.client.stop()
            await server.stop()

    asyncio.run(asyncio.wait_for(main(), 30))


def test_client_handshakes_and_reads_poses() -> None:
    async def body(h: Harness) -> None:
        await asyncio.wait_for(h.client.connected.wait(), 5)
        await h.server.send_pose(0, (0.1, 1.6, 0.2), (0.0, 0.0, 0.0, 1.0), sec=7, usec=500000)
        await h.server.send_raw(srv.pos_quat(0, (9, 9, 9), (0, 0, 0, 1), sender=srv.OTHER_SENDER))
        await h.server.send_raw(srv.message(srv.VELOCITY_TYPE, srv.DEVICE_SENDER, bytes(64)))
        await h.server.send_pose(0, (0.3, 1.5, 0.0), (0.0, 0.0, 0.0, 2.0))  # far from unit: bad
        await h.server.send_pose(3, (0.3, 1.5, 0.0), (0.0, 0.0, 0.0, 1.0))  # sensor not mapped
        await h.server.send_pose(0, (0.2, 1.7, 0.1), (0.0, 1.0, 0.0, 0.0))
        await until(lambda: len(h.samples) == 2)
        first, second = h.samples
        assert (first.body, first.source, first.tracker_time_s) == ("head", "vrpn", 7.5)
        np.testing.assert_allclose(first.pos_m, [0.1, 1.6, 0.2])
        np.testing.assert_allclose(second.quat, [0, 1, 0, 0])
        await until(lambda: h.rejects.total() == 2)
        assert h.rejects.snapshot() == {"vrpn": {"bad-pose": 1, "unmapped-sensor": 1}}
        # what the client sent: its cookie, then its own descriptions
        sent = h.server.received[0]
        assert sent[:24] == GOLDEN_COOKIE
        described, index = set(), 24
        while index < len(sent):
            header = wire.parse_header(sent[index : index + 24])
            payload = sent[index + 24 : index + 24 + header.payload_len]
            described.add((header.type, wire.parse_description(header, payload)[1]))
            index += 24 + header.body_len
        assert index == len(sent)
        assert {(-1, "Head0"), (-2, "vrpn_Tracker Pos_Quat")} <= described

    run(body)


def test_undescribed_and_unknown_system_types_are_counted_not_fatal() -> None:
    async def body(h: Harness) -> None:
        await asyncio.wait_for(h.client.connected.wait(), 5)
        await h.server.send_raw(srv.message(42, srv.DEVICE_SENDER, b"x"))
        await h.server.send_raw(srv.message(-77, 0, b""))
        await h.server.send_pose(0, (0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))
        await until(lambda: len(h.samples) == 1)
        assert h.rejects.snapshot() == {"vrpn": {"undescribed-type": 1, "unknown-system-type": 1}}
        assert h.client.sessions == 1

    run(body)


@pytest.mark.parametrize(
    ("cookie", "reason"),
    [
        (b"vrpn: ver. 08.01  0".ljust(24, b"\0"), "major-version"),
        (b"SSH-2.0-OpenSSH_9.6\r\n".ljust(24, b"\0"), "bad-cookie"),
        (b"vrpn: ver. 07", "truncated"),  # then the server hangs up
    ],
)
def test_wrong_cookies_are_counted_and_retried(cookie: bytes, reason: str) -> None:
    async def body(h: Harness) -> None:
        if reason == "truncated":
            await until(lambda: h.server.connections >= 1)
            await h.server.drop_clients()  # a short cookie then a hang-up
        await until(lambda: h.rejects.count("vrpn", reason) >= 1)
        await until(lambda: h.server.connections >= 2)  # it keeps retrying with back-off
        assert h.client.sessions == 0
        assert not h.client.connected.is_set()

    run(body, cookie=cookie, send_greeting=False)


@pytest.mark.parametrize(
    ("name", "attack", "reason"),
    [
        ("truncated header", srv.pos_quat(0, (0, 1, 0), (0, 0, 0, 1))[:10], "truncated"),
        ("disconnect mid-message", srv.pos_quat(0, (0, 1, 0), (0, 0, 0, 1))[:50], "truncated"),
        ("length below header", struct.pack(">IIIiiI", 8, 0, 0, 5, 9, 0), "bad-length"),
        ("length beyond any buffer", struct.pack(">IIIiiI", 10**9, 0, 0, 5, 9, 0), "bad-length"),
        ("short Pos_Quat body", srv.message(srv.POS_QUAT_TYPE, srv.DEVICE_SENDER, bytes(16)), None),
        ("bad description", srv.message(-2, 3, struct.pack(">i", 500) + b"x"), "bad-description"),
    ],
)
def test_protocol_violations_close_and_reconnect(
    name: str, attack: bytes, reason: str | None
) -> None:
    async def body(h: Harness) -> None:
        await asyncio.wait_for(h.client.connected.wait(), 5)
        await h.server.send_raw(attack)
        if reason == "truncated":
            await h.server.drop_clients()
        if reason is None:  # a short report is skipped, the connection stays up
            await until(lambda: h.rejects.count("vrpn", "short-payload") == 1)
            await h.server.send_pose(0, (0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))
            await until(lambda: len(h.samples) == 1)
            assert h.client.sessions == 1
            return
        await until(lambda: h.rejects.count("vrpn", reason) == 1)
        await until(lambda: h.client.sessions == 2)  # reconnected after the violation
        await h.server.send_pose(0, (0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))
        await until(lambda: len(h.samples) == 1)

    run(body)


def test_lying_length_that_stalls_is_timed_out() -> None:
    async def body(h: Harness) -> None:
        await asyncio.wait_for(h.client.connected.wait(), 5)
        header = struct.pack(">IIIiiI", 24 + 1000, 0, 0, srv.DEVICE_SENDER, srv.POS_QUAT_TYPE, 0)
        await h.server.send_raw(header + bytes(64))  # claims 1000 bytes, sends 64, then silence
        await until(lambda: h.rejects.count("vrpn", "stalled") == 1)
        await until(lambda: h.client.sessions == 2)

    run(body, body_timeout_s=0.3)


def test_reconnects_after_the_server_restarts_on_the_same_port() -> None:
    async def main() -> None:
        first = srv.VrpnTestServer()
        port = await first.start()
        h = Harness(first, port)
        await h.client.start()
        try:
            await asyncio.wait_for(h.client.connected.wait(), 5)
            await first.send_pose(0, (0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))
            await until(lambda: len(h.samples) == 1)
            await first.stop()
            await until(lambda: not h.client.connected.is_set())
            await asyncio.sleep(0.3)  # a few refused attempts while the server is down
            assert h.client.connect_failures >= 1
            second = srv.VrpnTestServer()
            await second.start(port)
            try:
                await asyncio.wait_for(h.client.connected.wait(), 5)
                await second.send_pose(0, (0.5, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))
                await until(lambda: len(h.samples) == 2)
            finally:
                await second.stop()
            assert h.client.sessions == 2
            assert h.samples[1].pos_m.tolist() == [0.5, 1.0, 0.0]
            assert h.rejects.total() == 0  # an orderly shutdown is not bad input
        finally:
            await h.client.stop()

    asyncio.run(asyncio.wait_for(main(), 30))


def test_stop_while_disconnected_and_twice() -> None:
    async def main() -> None:
        client = VrpnTrackerClient("Head0@tcp://127.0.0.1:9", lambda s: None, RejectCounter())
        await client.start()
        await asyncio.sleep(0.05)
        await client.stop()
        await client.stop()

    asyncio.run(asyncio.wait_for(main(), 10))
