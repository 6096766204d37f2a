"""DTrack edge: hand-written controller datagrams, strict rejections, round trips,
arbitrary bytes, world conversion, and real UDP on loopback."""

from __future__ import annotations

import asyncio
import math
import re
import socket
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from sparring.server.input.calibration import DTRACK_ROOM, IDENTITY
from sparring.server.input.dtrack import (
    DTrackBody,
    DTrackFrame,
    DTrackInertial,
    ParseError,
    build_datagram,
    format_frame,
    parse_datagram,
)
from sparring.server.input.dtrack_server import DTrackInput, frame_to_samples
from sparring.server.input.rejects import RejectCounter
from sparring.server.input.samples import MarkersSample, PoseSample

# A frame as a controller sends it: CR LF lines, 6d with angles, a hybrid body, markers, and
# lines we must skip. Body 0 is turned 90 degrees about the room's vertical (+Z): its matrix
# columns are (0 1 0), (-1 0 0), (0 0 1).
GOLDEN = (
    b"fr 21753\r\n"
    b"ts 39596.024000\r\n"
    b"ts2 1700000000 250000\r\n"
    b"6dcal 3\r\n"
    b"6d 2 [0 1.000][326.848 -187.216 1520.119 90.0000 0.0000 0.0000]"
    b"[0.000000 1.000000 0.000000 -1.000000 0.000000 0.000000 0.000000 0.000000 1.000000] "
    b"[2 -1.000][0.000 0.000 0.000 0.0 0.0 0.0]"
    b"[0 0 0 0 0 0 0 0 0]\r\n"
    b"6di 1 [1 3 0.12][10.0 20.0 30.0][1 0 0 0 1 0 0 0 1]\r\n"
    b"6df2 1 1 [0 1.000 6 2][1 2 3][1 0 0 0 1 0 0 0 1][0 0.0 0.0]\r\n"
    b"st 1 [0 3][1 2 3]\r\n"
    b"3d 2 [74 1.000][-51.251 1.839 1302.339] [75 0.500][123.4 -56.7 890.1]\r\n"
)


def test_golden_datagram_parses_to_the_frame() -> None:
    frame = parse_datagram(GOLDEN)
    assert frame.frame == 21753
    assert frame.ts_s == 39596.024
    assert frame.ts2_s == pytest.approx(1700000000.25)
    assert frame.tracker_time_s == frame.ts2_s
    assert frame.calibrated == 3
    body, untracked = frame.bodies
    assert (body.id, body.quality, body.tracked) == (0, 1.0, True)
    assert body.pos_mm.tolist() == [326.848, -187.216, 1520.119]
    np.testing.assert_array_equal(body.rot, [[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    assert (untracked.id, untracked.tracked) == (2, False)  # zeros matrix allowed: untracked
    (hybrid,) = frame.inertial
    assert (hybrid.id, hybrid.state, hybrid.drift_deg, hybrid.tracked) == (1, 3, 0.12, True)
    assert frame.marker_ids.tolist() == [74, 75]
    assert frame.marker_quality.tolist() == [1.0, 0.5]
    np.testing.assert_array_equal(frame.marker_mm[1], [123.4, -56.7, 890.1])


def test_golden_frame_to_world_samples() -> None:
    frame = parse_datagram(GOLDEN)
    result = frame_to_samples(frame, t_s=5.0, body_names={0: "head"}, inertial_names={1: "hand"})
    head, hand = result.poses
    assert (head.body, head.t_s, head.source, head.tracker_time_s) == (
        "head",
        5.0,
        "dtrack",
        frame.ts2_s,
    )
    # room (x, y, z) mm -> world (x, z, -y) m
    np.testing.assert_allclose(head.pos_m, [0.326848, 1.520119, 0.187216])
    # 90 degrees about the room's vertical is 90 degrees about the world's vertical (+Y)
    np.testing.assert_allclose(head.quat, [0, math.sqrt(0.5), 0, math.sqrt(0.5)], atol=1e-15)
    np.testing.assert_allclose(hand.pos_m, [0.01, 0.03, -0.02])
    assert result.unmapped == 0
    assert isinstance(result.markers, MarkersSample)
    np.testing.assert_allclose(result.markers.pos_m[0], [-0.051251, 1.302339, -0.001839])
    assert result.markers.ids.tolist() == [74, 75]


def test_unnamed_tracked_bodies_are_counted_and_untracked_skipped() -> None:
    frame = parse_datagram(GOLDEN)
    result = frame_to_samples(frame, t_s=0.0, body_names={2: "ghost"})
    assert result.poses == ()
    assert result.unmapped == 2  # body 0 and hybrid 1 are tracked but unnamed; 2 is untracked


def test_out_of_range_after_calibration_is_dropped() -> None:
    from sparring.server.input.calibration import Calibration

    far = Calibration(axes=DTRACK_ROOM.axes, scale=0.001, offset_m=np.array([2e4, 0.0, 0.0]))
    result = frame_to_samples(parse_datagram(GOLDEN), t_s=0.0, body_names={0: "h"}, calibration=far)
    assert (result.poses, result.out_of_range) == ((), 1)


BAD: list[tuple[bytes, str]] = [
    (b"", "no 'fr'"),
    (b"6d 0\r\n", "no 'fr'"),
    (b"fr x\r\n", "line 1 ('fr'): frame counter"),
    (b"fr -3\r\n", "line 1 ('fr')"),
    (b"fr 1 2\r\n", "line 1 ('fr'): expected one value"),
    (b"fr 1\r\nfr 2\r\n", "line 2 ('fr'): line type repeated"),
    (b"fr 1\r\nts nan\r\n", "line 2 ('ts'): timestamp"),
    (b"fr 1\r\nts2 5 1000000\r\n", "line 2 ('ts2'): microseconds"),
    (b"fr 1\r\n6d 2 [0 1][1 2 3][1 0 0 0 1 0 0 0 1]\r\n", "line 2 ('6d'): count 2 needs 6"),
    (b"fr 1\r\n6d 1 [0 1][1 2 3][1 0 0 0 1 0 0 0 1] [1 1]\r\n", "count 1 needs 3 blocks, found 4"),
    (b"fr 1\r\n6d 1 [0 1][1 2 3][1 0 0 0 1 0 0 0 1\r\n", "line 2 ('6d'): unbalanced"),
    (b"fr 1\r\n6d 1 [0 1]][1 2 3][1 0 0 0 1 0 0 0 1]\r\n", "line 2 ('6d'): unbalanced"),
    (b"fr 1\r\n6d 1 [0 [1][1 2 3][1 0 0 0 1 0 0 0 1]\r\n", "line 2 ('6d'): unbalanced"),
    (b"fr 1\r\n6d 1 [0 1] x [1 2 3][1 0 0 0 1 0 0 0 1]\r\n", "garbage between blocks"),
    (b"fr 1\r\n6d [0 1][1 2 3][1 0 0 0 1 0 0 0 1]\r\n", "line 2 ('6d'): expected a count"),
    (b"fr 1\r\n6d 1 [0][1 2 3][1 0 0 0 1 0 0 0 1]\r\n", "needs [id quality]"),
    (b"fr 1\r\n6d 1 [0 1][1 2][1 0 0 0 1 0 0 0 1]\r\n", "position block has 2 values"),
    (b"fr 1\r\n6d 1 [0 1][1 2 3][1 0 0 0 1 0 0 0]\r\n", "rotation block has 8 values"),
    (b"fr 1\r\n6d 1 [0 1][1 2 inf][1 0 0 0 1 0 0 0 1]\r\n", "not a finite number"),
    (b"fr 1\r\n6d 1 [0 1][1 2 1_0][1 0 0 0 1 0 0 0 1]\r\n", "not a finite number"),
    (b"fr 1\r\n6d 1 [0 1][1 2 3e9][1 0 0 0 1 0 0 0 1]\r\n", "beyond"),
    (b"fr 1\r\n6d 1 [0 1][1 2 3][2 0 0 0 1 0 0 0 1]\r\n", "not orthonormal"),
    (b"fr 1\r\n6d 1 [0 1][1 2 3][1 0 0 0 1 0 0 0 -1]\r\n", "a mirror"),
    (b"fr 1\r\n6d 1 [-1 1][1 2 3][1 0 0 0 1 0 0 0 1]\r\n", "body id"),
    (b"fr 1\r\n6di 1 [0 7 0][1 2 3][1 0 0 0 1 0 0 0 1]\r\n", "state 7"),
    (b"fr 1\r\n3d 1001\r\n", "count 1001 exceeds 1000"),
    (b"fr 1\r\n3d 3 [1 1][0 0 0]\r\n", "count 3 needs 6 blocks, found 2"),
    (b"fr 1\r\n3d 1 [1 1][0 0 0]\r\n3d 0\r\n", "line 3 ('3d'): line type repeated"),
    (b"fr 1\r\n\xff\r\n", "not ASCII"),
    (b"fr 1\0\r\n", "NUL byte"),
    (GOLDEN[:200], "unbalanced"),  # truncated in the middle of a block
    (b"fr 1\r\n" + b" " * 70000, "exceeds"),
]


@pytest.mark.parametrize(("data", "message"), BAD)
def test_bad_datagrams_raise_parse_error_naming_the_problem(data: bytes, message: str) -> None:
    with pytest.raises(ParseError, match=re.escape(message)):
        parse_datagram(data)


def test_lenient_where_dtrack_is() -> None:
    # extra values in blocks, unknown lines, blank lines, LF only, a trailing NUL, tabs
    frame = parse_datagram(b"\nfr 9\n6dj 1 1 [0 2][x]\n\n3d\t1 [4 1 9 9][1 2 3 4]\n\0\0")
    assert frame.frame == 9
    assert frame.marker_ids.tolist() == [4]
    assert parse_datagram(b"fr 1\r\n6d 0\r\n").bodies == ()
    assert not parse_datagram(b"fr 1\r\n").has_markers
    assert parse_datagram(b"fr 1\r\n3d 0\r\n").has_markers


finite = st.floats(-5000, 5000, allow_nan=False)
rotation_matrices = st.integers(0, 2**32 - 1).map(
    lambda s: Rotation.random(random_state=s).as_matrix()
)


@st.composite
def frames(draw: st.DrawFn) -> DTrackFrame:
    n_bodies = draw(st.integers(0, 4))
    bodies = tuple(
        DTrackBody(
            draw(st.integers(0, 20)),
            draw(st.sampled_from([1.0, 0.5, -1.0])),
            draw(arrays(np.float64, 3, elements=finite)),
            draw(rotation_matrices),
        )
        for _ in range(n_bodies)
    )
    inertial = tuple(
        DTrackInertial(
            draw(st.integers(0, 5)),
            draw(st.integers(1, 3)),
            draw(st.floats(0, 10)),
            draw(arrays(np.float64, 3, elements=finite)),
            draw(rotation_matrices),
        )
        for _ in range(draw(st.integers(0, 2)))
    )
    n_markers = draw(st.integers(0, 5))
    return DTrackFrame(
        frame=draw(st.integers(0, 2**32 - 1)),
        ts_s=draw(st.none() | st.integers(0, 86_399_999_999).map(lambda us: us / 1e6)),
        ts2_s=draw(st.none() | st.integers(0, 2**31 * 10**6).map(lambda us: us / 1e6)),
        calibrated=draw(st.none() | st.integers(0, 50)),
        bodies=bodies,
        inertial=inertial,
        marker_ids=np.arange(1, n_markers + 1),
        marker_quality=np.ones(n_markers),
        marker_mm=draw(arrays(np.float64, (n_markers, 3), elements=finite)),
        has_markers=draw(st.booleans()),
    )


@settings(max_examples=150)
@given(frames())
def test_format_then_parse_round_trips(frame: DTrackFrame) -> None:
    back = parse_datagram(format_frame(frame))
    assert (back.frame, back.calibrated, back.has_markers) == (
        frame.frame,
        frame.calibrated,
        frame.has_markers,
    )
    for got, want in ((back.ts_s, frame.ts_s), (back.ts2_s, frame.ts2_s)):
        assert (got is None) == (want is None)
        if want is not None:
            assert got == pytest.approx(want, abs=1e-6)
    for got_b, want_b in zip(
        back.bodies + back.inertial, frame.bodies + frame.inertial, strict=True
    ):
        assert got_b.id == want_b.id
        np.testing.assert_array_equal(got_b.pos_mm, want_b.pos_mm)
        np.testing.assert_array_equal(got_b.rot, want_b.rot)
    np.testing.assert_array_equal(back.marker_mm, frame.marker_mm)
    np.testing.assert_array_equal(back.marker_ids, frame.marker_ids)


@settings(max_examples=400)
@given(
    st.one_of(
        st.binary(max_size=400),
        st.text(alphabet="fr6d3i []0123456789.-\r\nts2ecal", max_size=200).map(str.encode),
        st.integers(0, len(GOLDEN)).map(lambda n: GOLDEN[:n]),
        st.tuples(st.integers(0, len(GOLDEN) - 1), st.integers(0, 255)).map(
            lambda p: GOLDEN[: p[0]] + bytes([p[1]]) + GOLDEN[p[0] + 1 :]
        ),
    )
)
def test_arbitrary_bytes_raise_only_parse_error(data: bytes) -> None:
    try:
        frame = parse_datagram(data)
    except ParseError:
        return
    # whatever parses converts without error too
    frame_to_samples(frame, t_s=0.0, body_names={0: "head"}, inertial_names={1: "hand"})


def test_build_datagram_from_values() -> None:
    turn = Rotation.from_euler("z", 30, degrees=True).as_matrix()
    data = build_datagram(
        12, bodies=[(0, 0.9, [100.0, 200.0, 1700.0], turn)], ts_s=1.5, markers=[(1, 1.0, [1, 2, 3])]
    )
    assert data.startswith(b"fr 12\r\nts 1.500000\r\n6d 1 [0 0.9][100.0 200.0 1700.0][")
    assert data.endswith(b"\r\n3d 1 [1 1.0][1.0 2.0 3.0]\r\n")
    frame = parse_datagram(data)
    np.testing.assert_array_equal(frame.bodies[0].rot, turn)
    assert "3d" not in build_datagram(1).decode()


def test_identity_calibration_keeps_tracker_units() -> None:
    result = frame_to_samples(
        parse_datagram(GOLDEN), t_s=0.0, body_names={0: "head"}, calibration=IDENTITY
    )
    assert result.poses[0].pos_m.tolist() == [326.848, -187.216, 1520.119]


# ---------------------------------------------------------------- the UDP edge


def test_dtrack_datagrams_over_udp() -> None:
    async def main() -> None:
        poses: list[PoseSample] = []
        markers: list[MarkersSample] = []
        rejects = RejectCounter()
        clock_values = iter(range(100, 200))
        edge = DTrackInput(
            poses.append,
            rejects,
            on_markers=markers.append,
            host="127.0.0.1",
            port=0,
            clock=lambda: float(next(clock_values)),
        )
        host, port = await edge.start()
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.sendto(GOLDEN, (host, port))
            sock.sendto(GOLDEN[:150], (host, port))  # truncated datagram
            sock.sendto(b"\x00\x01garbage", (host, port))
            sock.sendto(
                build_datagram(21754, bodies=[(0, 1.0, [0, 0, 1600], np.eye(3))]), (host, port)
            )
            deadline = time.monotonic() + 5
            while len(poses) < 2 or rejects.count(reason="bad-datagram") < 2:
                assert time.monotonic() < deadline
                await asyncio.sleep(0.01)
        finally:
            sock.close()
            await edge.stop()
        assert [p.body for p in poses] == ["head", "head"]
        assert [p.t_s for p in poses] == [100.0, 103.0]
        np.testing.assert_allclose(poses[1].pos_m, [0, 1.6, 0])
        assert len(markers) == 1
        assert edge.last_frame == 21754
        # GOLDEN's hybrid body 1 is tracked but not named by default
        assert rejects.snapshot() == {"dtrack": {"bad-datagram": 2, "unmapped-body": 1}}

    asyncio.run(asyncio.wait_for(main(), 30))
