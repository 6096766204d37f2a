"""OSC edge: golden bytes through python-osc and osc_parse, rejections, and real UDP sockets
(python-osc's SimpleUDPClient and liblo's oscsend as an independent second peer)."""

from __future__ import annotations

import asyncio
import logging
import math
import shutil
import socket
import struct
import subprocess
import time
from collections.abc import Callable, Coroutine
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pythonosc.osc_bundle_builder import OscBundleBuilder
from pythonosc.osc_message import OscMessage
from pythonosc.osc_message_builder import OscMessageBuilder, build_msg
from pythonosc.udp_client import SimpleUDPClient

from sparring.server.input import osc_parse
from sparring.server.input.calibration import IDENTITY
from sparring.server.input.osc_parse import ParseError
from sparring.server.input.osc_server import OscInput, precheck
from sparring.server.input.rejects import RejectCounter
from sparring.server.input.samples import CharacterCommand, OrderCommand, PoseSample


def osc_string(text: str) -> bytes:
    raw = text.encode() + b"\0"
    return raw + b"\0" * (-len(raw) % 4)


def osc_message(address: str, tags: str, *values: bytes) -> bytes:
    return osc_string(address) + osc_string("," + tags) + b"".join(values)


def nested_bundle(content: bytes, depth: int) -> bytes:
    """content wrapped in depth bundles (timetag 1: immediately)."""
    for _ in range(depth):
        content = b"#bundle\0" + struct.pack(">Q", 1) + struct.pack(">i", len(content)) + content
    return content


f32 = struct.Struct(">f").pack
i32 = struct.Struct(">i").pack

# ---------------------------------------------------------------- golden bytes

GOLDEN_POSE = bytes.fromhex(
    "2f747261636b65722f686561642f706f73650000"  # "/tracker/head/pose" + 2 NUL = 20 bytes
    "2c66666666666666000000"  # ",fffffff" + NUL padded to 12 bytes (11 + 1 below)
    "00"
    "3f000000" "3fc00000" "be800000"  # 0.5 1.5 -0.25
    "00000000" "00000000" "00000000" "3f800000"  # quaternion 0 0 0 1
)  # fmt: skip


def test_golden_pose_bytes_match_python_osc_and_parse() -> None:
    assert build_msg("/tracker/head/pose", [0.5, 1.5, -0.25, 0.0, 0.0, 0.0, 1.0]).dgram == (
        GOLDEN_POSE
    )
    message = OscMessage(GOLDEN_POSE)
    sample = osc_parse.parse_pose(message.address, message.params, t_s=2.0, source="osc")
    assert sample.body == "head"
    assert sample.pos_m.tolist() == [0.5, 1.5, -0.25]
    assert sample.quat.tolist() == [0.0, 0.0, 0.0, 1.0]
    assert sample.t_s == 2.0


GOLDEN_CASES: list[tuple[str, bytes, Callable[[OscMessage], object], object]] = [
    (
        "pose with int and double arguments",
        osc_message(
            "/tracker/hmd/pose",
            "idffffi",
            i32(1),
            struct.pack(">d", 2.0),
            f32(3.0),
            f32(0.0),
            f32(0.0),
            f32(0.0),
            i32(1),
        ),
        lambda m: osc_parse.parse_pose(m.address, m.params, t_s=0.0, source="osc").pos_m.tolist(),
        [1.0, 2.0, 3.0],
    ),
    (
        "w-first quaternion",
        osc_message("/tracker/head/pose", "fffffff", *map(f32, (0, 0, 0, 0, 1, 0, 0))),
        lambda m: osc_parse.parse_pose(
            m.address, m.params, t_s=0.0, source="osc", quat_order="wxyz"
        ).quat.tolist(),
        [1.0, 0.0, 0.0, 0.0],
    ),
    (
        "order",
        osc_message("/fighter/order", "s", osc_string("kick-left")),
        lambda m: osc_parse.parse_order(m.params, source="osc:127.0.0.1"),
        OrderCommand("kick-left", "osc:127.0.0.1"),
    ),
    (
        "character",
        osc_message("/fighter/character", "s", osc_string("tall_2")),
        lambda m: osc_parse.parse_character(m.params, source="osc"),
        CharacterCommand("tall_2", "osc"),
    ),
]


@pytest.mark.parametrize(("name", "data", "parse", "expected"), GOLDEN_CASES)
def test_golden_messages(
    name: str, data: bytes, parse: Callable[[OscMessage], object], expected: object
) -> None:
    assert parse(OscMessage(data)) == expected


def test_dtrack6d_message_uses_column_major_matrix_and_room_calibration() -> None:
    # 90 degrees about the room's vertical (+Z): columns (0 1 0), (-1 0 0), (0 0 1)
    columns = [0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    sample = osc_parse.parse_dtrack6d(
        [0, 100.0, 200.0, 1700.0, *columns], t_s=1.0, source="osc", body_names={0: "head"}
    )
    np.testing.assert_allclose(sample.pos_m, [0.1, 1.7, -0.2])
    # ... which is 90 degrees about the world's vertical (+Y)
    np.testing.assert_allclose(sample.quat, [0, math.sqrt(0.5), 0, math.sqrt(0.5)], atol=1e-15)


REJECTED: list[tuple[str, Callable[[], object]]] = [
    ("too few", lambda: osc_parse.pose_values([0.0] * 6)),
    ("too many", lambda: osc_parse.pose_values([0.0] * 8)),
    ("string", lambda: osc_parse.pose_values(["1", 0, 0, 0, 0, 0, 1])),
    ("bool", lambda: osc_parse.pose_values([True, 0, 0, 0, 0, 0, 1])),
    ("nan", lambda: osc_parse.pose_values([math.nan, 0, 0, 0, 0, 0, 1])),
    ("inf", lambda: osc_parse.pose_values([0, math.inf, 0, 0, 0, 0, 1])),
    ("far", lambda: osc_parse.pose_values([0, 0, 1.0001e4, 0, 0, 0, 1])),
    ("zero quat", lambda: osc_parse.pose_values([0, 0, 0, 0, 0, 0, 0])),
    ("long quat", lambda: osc_parse.pose_values([0, 0, 0, 0, 0, 0, 1.5])),
    ("bad body", lambda: osc_parse.pose_body("/tracker/he ad/pose")),
    ("nested body", lambda: osc_parse.pose_body("/tracker/a/b/pose")),
    ("empty body", lambda: osc_parse.pose_body("/tracker//pose")),
    ("unknown order", lambda: osc_parse.parse_order(["kick-up"], source="osc")),
    ("order not str", lambda: osc_parse.parse_order([1], source="osc")),
    ("two orders", lambda: osc_parse.parse_order(["kick-left", "kick-right"], source="osc")),
    ("bad character", lambda: osc_parse.parse_character(["../etc"], source="osc")),
    ("6d id", lambda: osc_parse.parse_dtrack6d([0.5] + [0.0] * 12, **DT6)),
    ("6d unknown id", lambda: osc_parse.parse_dtrack6d([3] + [0.0] * 12, **DT6)),
    (
        "6d mirror",
        lambda: osc_parse.parse_dtrack6d([0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, -1], **DT6),
    ),
    ("6d count", lambda: osc_parse.parse_dtrack6d([0, 0, 0, 0], **DT6)),
]
DT6: dict[str, Any] = {"t_s": 0.0, "source": "osc", "body_names": {0: "head"}}


@pytest.mark.parametrize(("name", "call"), REJECTED)
def test_rejections_raise_parse_error(name: str, call: Callable[[], object]) -> None:
    with pytest.raises(ParseError):
        call()


def test_near_unit_quaternion_is_normalised() -> None:
    _, quat = osc_parse.pose_values([0, 0, 0, 0, 0, 0, 1.01])
    assert quat == (0.0, 0.0, 0.0, 1.0)


def test_precheck_refuses_what_python_osc_handles_badly() -> None:
    assert precheck(GOLDEN_POSE) is None
    assert precheck(b"/" + b"a" * 5000) == "garbage"  # no address terminator in reach
    assert precheck(b"/x" * 5000) == "oversize"
    assert precheck(osc_message("/tracker/head/pose", "c", i32(65))) == "unsupported-type-tag"


# ---------------------------------------------------------------- the protocol, no socket


class Edge:
    """An OscInput whose datagram protocol is driven directly (no socket)."""

    def __init__(self, **kwargs: Any) -> None:
        self.samples: list[PoseSample] = []
        self.commands: list[object] = []
        self.rejects = RejectCounter()
        self.input = OscInput(self.samples.append, self.commands.append, self.rejects, **kwargs)
        from sparring.server.input.osc_server import _Protocol

        self.protocol = _Protocol(self.input)

    def feed(self, data: bytes, host: str = "127.0.0.1") -> None:
        self.protocol.datagram_received(data, (host, 50000))


@settings(max_examples=300, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.one_of(
        st.binary(max_size=300),
        st.binary(max_size=200).map(lambda b: b"/" + b),
        st.binary(max_size=200).map(lambda b: b"#bundle\0" + b),
        st.binary(max_size=64).map(lambda b: GOLDEN_POSE[:40] + b),
    )
)
def test_arbitrary_datagrams_never_raise_and_are_accounted(data: bytes) -> None:
    edge = Edge()
    loud = LoudRecords()
    logging.getLogger().addHandler(loud)
    try:
        edge.feed(data)
    finally:
        logging.getLogger().removeHandler(loud)
    assert edge.rejects.total() + len(edge.samples) + len(edge.commands) == 1
    assert loud.records == []  # bad input is logged at DEBUG only, python-osc's included


class LoudRecords(logging.Handler):
    """Collects log records above DEBUG from any logger."""

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


@pytest.mark.parametrize(
    ("name", "data"),
    [
        # python-osc 1.10 loops forever on a negative element size (it steps back onto it)
        ("negative element size", b"#bundle\0" + bytes(8) + struct.pack(">i", -4)),
        ("element past the end", b"#bundle\0" + bytes(8) + struct.pack(">i", 400) + GOLDEN_POSE),
        ("non-message element", b"#bundle\0" + bytes(8) + struct.pack(">i", 4) + b"abcd"),
        ("nested too deep", nested_bundle(GOLDEN_POSE, 6)),
        ("deep recursion", nested_bundle(GOLDEN_POSE, 3000)[:8000]),
    ],
)
def test_hostile_bundles_are_refused_quickly(name: str, data: bytes) -> None:
    edge = Edge()
    started = time.monotonic()
    edge.feed(data)
    assert time.monotonic() - started < 1.0
    assert edge.samples == []
    assert edge.rejects.count("osc") == 1


def test_shallow_nested_bundle_is_accepted() -> None:
    edge = Edge()
    edge.feed(nested_bundle(GOLDEN_POSE, 3))
    assert [s.body for s in edge.samples] == ["head"]


def test_protocol_counts_each_kind_of_bad_input() -> None:
    edge = Edge(command_networks=["10.0.0.0/8"])
    edge.feed(b"garbage")
    edge.feed(b"/\xff\xfe\0,s\0\0abc\0")  # invalid UTF-8 address: escapes python-osc's ParseError
    edge.feed(build_msg("/nowhere", [1]).dgram)
    edge.feed(build_msg("/tracker/*/pose", [0.0] * 6 + [1.0]).dgram)
    edge.feed(build_msg("/tracker/head/pose", [0.0] * 6).dgram)
    edge.feed(build_msg("/fighter/order", ["kick-left"]).dgram)  # loopback not allowed here
    edge.feed(build_msg("/fighter/order", ["kick-left"]).dgram, host="10.1.2.3")
    edge.feed(build_msg("/fighter/order", ["kick-left"]).dgram, host="::ffff:10.1.2.3")
    assert edge.rejects.snapshot() == {
        "osc": {
            "garbage": 2,
            "unknown-address": 1,
            "pattern-address": 1,
            "bad-pose": 1,
            "command-not-allowed": 1,
        }
    }
    assert edge.commands == [
        OrderCommand("kick-left", "osc:10.1.2.3"),
        OrderCommand("kick-left", "osc:::ffff:10.1.2.3"),
    ]


def test_failing_callback_is_counted_not_raised() -> None:
    rejects = RejectCounter()

    def full(sample: PoseSample) -> None:
        raise asyncio.QueueFull

    from sparring.server.input.osc_server import _Protocol

    protocol = _Protocol(OscInput(full, lambda c: None, rejects))
    protocol.datagram_received(GOLDEN_POSE, ("127.0.0.1", 1))
    assert rejects.snapshot() == {"osc": {"enqueue-failed": 1}}


def test_bundle_with_future_timetag_is_handled_at_once() -> None:
    edge = Edge()
    bundle = OscBundleBuilder(time.time() + 3600)  # type: ignore[arg-type]  # an hour ahead: python-osc would sleep
    for body in ("head", "hand"):
        builder = OscMessageBuilder("/tracker/" + body + "/pose")
        for v in (0.1, 1.6, 0.2, 0.0, 0.0, 0.0, 1.0):
            builder.add_arg(v, "f")
        bundle.add_content(builder.build())
    started = time.monotonic()
    edge.feed(bundle.build().dgram)
    assert time.monotonic() - started < 1.0  # would be an hour with strict timing
    assert [s.body for s in edge.samples] == ["head", "hand"]


# ---------------------------------------------------------------- real sockets


def run(coro: Coroutine[Any, Any, None]) -> None:
    asyncio.run(asyncio.wait_for(coro, 30))


async def wait_for(predicate: Callable[[], bool], timeout_s: float = 5.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, "timed out waiting for the input edge"
        await asyncio.sleep(0.01)


def test_python_osc_client_over_udp() -> None:
    async def main() -> None:
        samples: list[PoseSample] = []
        commands: list[object] = []
        rejects = RejectCounter()
        edge = OscInput(samples.append, commands.append, rejects, host="127.0.0.1", port=0)
        host, port = await edge.start()
        try:
            client = SimpleUDPClient(host, port)
            client.send_message("/tracker/head/pose", [0.1, 1.6, 0.2, 0.0, 0.0, 0.0, 1.0])
            client.send_message("/fighter/order", "punch-left")
            client.send_message("/fighter/character", "heavy")
            client.send_message("/unknown", 3)
            await wait_for(lambda: len(commands) == 2 and rejects.total() == 1)
        finally:
            await edge.stop()
        assert len(samples) == 1
        np.testing.assert_allclose(samples[0].pos_m, [0.1, 1.6, 0.2], rtol=1e-6)
        assert samples[0].source == "osc"
        assert commands == [
            OrderCommand("punch-left", "osc:127.0.0.1"),
            CharacterCommand("heavy", "osc:127.0.0.1"),
        ]
        assert rejects.snapshot() == {"osc": {"unknown-address": 1}}

    run(main())


def test_flood_of_garbage_and_poses_is_all_accounted() -> None:
    async def main() -> None:
        samples: list[PoseSample] = []
        rejects = RejectCounter()
        edge = OscInput(samples.append, lambda c: None, rejects, host="127.0.0.1", port=0)
        host, port = await edge.start()
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            pose = build_msg("/tracker/head/pose", [0.0, 1.6, 0.0, 0.0, 0.0, 0.0, 1.0]).dgram
            for i in range(500):  # bounded, loopback only
                sock.sendto(pose if i % 2 else b"\x00garbage%d" % i, (host, port))
                if i % 20 == 0:  # asyncio reads one datagram per loop pass: let it drain
                    await asyncio.sleep(0.002)
            await wait_for(lambda: len(samples) + rejects.total() >= 500)
        finally:
            sock.close()
            await edge.stop()
        assert len(samples) == 250
        assert rejects.snapshot() == {"osc": {"garbage": 250}}

    run(main())


OSCSEND = shutil.which("oscsend")


def test_liblo_oscsend_pose_and_order() -> None:
    # liblo-tools is installed by .ci/run (Debian package); a missing tool is a broken setup.
    assert OSCSEND is not None, "oscsend missing: apt-get install liblo-tools"

    async def main() -> None:
        samples: list[PoseSample] = []
        commands: list[object] = []
        rejects = RejectCounter()
        edge = OscInput(samples.append, commands.append, rejects, host="127.0.0.1", port=0)
        host, port = await edge.start()
        try:
            pose = ["/tracker/head/pose", "fffffff", "0.25", "1.75", "-0.5", "0", "0", "0", "1"]
            for args in (pose, ["/fighter/order", "s", "kick-right"]):
                proc = await asyncio.create_subprocess_exec(OSCSEND, host, str(port), *args)
                assert await proc.wait() == 0
            await wait_for(lambda: len(samples) == 1 and len(commands) == 1)
        finally:
            await edge.stop()
        assert samples[0].body == "head"
        assert samples[0].pos_m.tolist() == [0.25, 1.75, -0.5]
        assert samples[0].quat.tolist() == [0.0, 0.0, 0.0, 1.0]
        assert commands == [OrderCommand("kick-right", "osc:127.0.0.1")]
        assert rejects.total() == 0

    run(main())


def test_oscsend_is_a_real_independent_peer() -> None:
    # Sanity: oscsend's bytes for the pose are the same golden bytes we decode above.
    assert OSCSEND is not None, "oscsend missing: apt-get install liblo-tools"
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    receiver.settimeout(5)
    port = receiver.getsockname()[1]
    try:
        args = ["/tracker/head/pose", "fffffff", "0.5", "1.5", "-0.25", "0", "0", "0", "1"]
        subprocess.run([OSCSEND, "127.0.0.1", str(port), *args], check=True, timeout=10)
        data, _ = receiver.recvfrom(2048)
    finally:
        receiver.close()
    assert data == GOLDEN_POSE


def test_identity_calibration_is_the_osc_default() -> None:
    assert IDENTITY.is_identity
