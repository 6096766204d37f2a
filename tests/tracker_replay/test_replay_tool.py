"""sparring-replay: tracks from files, the synthetic user, real-timed sends over OSC and DTrack."""

from __future__ import annotations

import asyncio
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pythonosc.osc_message import OscMessage

from sparring.clients.tracker_replay import sender, synthetic, tracks
from sparring.server.input import dtrack
from sparring.server.input.calibration import DTRACK_ROOM
from sparring.server.input.dtrack_server import frame_to_samples


def test_synthetic_user_stays_in_the_room_and_moves_like_a_person() -> None:
    t = np.arange(0.0, 120.0, 1 / 120)
    pos, rot = synthetic.head_pose(t)
    assert np.all(np.abs(pos[:, [0, 2]]) <= synthetic.ROOM_HALF_M + 1e-9)
    assert 1.1 < pos[:, 1].min() < 1.3 and pos[:, 1].max() < 1.75  # crouches and stands
    speed = np.linalg.norm(np.diff(pos, axis=0), axis=1) * 120
    assert np.median(speed) < 1.0 and speed.max() < 3.0  # walking, with quick dodges
    np.testing.assert_allclose(np.linalg.norm(rot, axis=1), 1.0, atol=1e-12)
    # It is a pure function of time: the same every run.
    np.testing.assert_array_equal(
        synthetic.head_position_m(t[:10]), synthetic.head_position_m(t[:10])
    )


def test_csv_and_jsonl_tracks_load_and_interpolate(tmp_path: Path) -> None:
    csv = tmp_path / "rec.csv"
    csv.write_text("t_s,x_m,y_m,z_m,qx,qy,qz,qw\n0,0,1.6,0,0,0,0,1\n1,1,1.6,0,0,0,0,1\n")
    track = tracks.load(csv)
    pos, _ = track.sample(0.25)
    np.testing.assert_allclose(pos, [0.25, 1.6, 0.0])
    jsonl = tmp_path / "rec.jsonl"
    jsonl.write_text(
        '{"t_s":0,"x_m":0,"y_m":1.6,"z_m":0,"qx":0,"qy":0,"qz":0,"qw":1}\n'
        '{"t_s":0.5,"x_m":0,"y_m":1.7,"z_m":0,"qx":0,"qy":0,"qz":0,"qw":1}\n'
    )
    assert tracks.load(jsonl).duration_s == 0.5


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t,x\n0,0\n", ":1: the header"),
        (
            "t_s,x_m,y_m,z_m,qx,qy,qz,qw\n0,0,1.6,0,0,0,0,1\n0,0,1.6,0,0,0,0,1\n",
            ":3: t_s does not increase",
        ),
        (
            "t_s,x_m,y_m,z_m,qx,qy,qz,qw\n0,0,1.6,0,0,0,0,1\n1,0,nan,0,0,0,0,1\n",
            ":3: a value is not finite",
        ),
        (
            "t_s,x_m,y_m,z_m,qx,qy,qz,qw\n0,0,1.6,0,0,0,0,2\n1,0,1.6,0,0,0,0,1\n",
            ":2: not a unit quaternion",
        ),
        ("t_s,x_m,y_m,z_m,qx,qy,qz,qw\n0,0,1.6\n", ":2: 3 values"),
    ],
)
def test_bad_recordings_name_the_line(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(tracks.ParseError, match=message):
        tracks.load(path)


def _receive(n: int, send: object) -> list[bytes]:
    async def go() -> list[bytes]:
        got: list[bytes] = []
        loop = asyncio.get_running_loop()

        class Sink(asyncio.DatagramProtocol):
            def datagram_received(self, data: bytes, addr: object) -> None:
                got.append(data)

        transport, _ = await loop.create_datagram_endpoint(Sink, local_addr=("127.0.0.1", 0))
        port = transport.get_extra_info("sockname")[1]
        stats = await send(port)  # type: ignore[operator]
        await asyncio.sleep(0.05)
        transport.close()
        assert stats.sent == n
        return got

    return asyncio.run(go())


def test_osc_sends_at_the_chosen_rate_and_decodes() -> None:
    pose = synthetic.head_pose
    got = _receive(
        30,
        lambda port: sender.send_track(
            "127.0.0.1", port, pose, sender.osc_pose_datagram("head"), rate_hz=60.0, duration_s=0.5
        ),
    )
    assert len(got) == 30
    msg = OscMessage(got[10])
    assert msg.address == "/tracker/head/pose"
    np.testing.assert_allclose(msg.params[:3], synthetic.head_position_m(10 / 60), atol=1e-6)


def test_dtrack_datagrams_round_trip_through_the_server_parser() -> None:
    encode = sender.dtrack_pose_datagram(body_id=0)
    pos, q = np.array([0.4, 1.62, -0.3]), synthetic.head_orientation(1.0)
    frame = dtrack.parse_datagram(encode(7, 1.0, pos, q))
    assert frame.frame == 7
    samples = frame_to_samples(
        frame,
        t_s=0.0,
        body_names={0: "head"},
        inertial_names={},
        calibration=DTRACK_ROOM,
        source="dtrack",
    )
    head = samples.poses[0]
    np.testing.assert_allclose(head.pos_m, pos, atol=1e-6)
    assert abs(abs(float(np.dot(head.quat, q))) - 1.0) < 1e-6


def test_cli_rejects_a_bad_rate_and_a_bad_file(tmp_path: Path) -> None:
    run = [sys.executable, "-m", "sparring.clients.tracker_replay.cli"]
    r = subprocess.run([*run, "--rate-hz", "1000"], capture_output=True, text=True)
    assert r.returncode == 2 and "30..300" in r.stderr
    bad = tmp_path / "x.csv"
    bad.write_text("nope\n")
    r = subprocess.run([*run, "--file", str(bad)], capture_output=True, text=True)
    assert r.returncode == 2 and "x.csv:1" in r.stderr
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        r = subprocess.run(
            [*run, "--port", str(port), "--duration-s", "0.2", "--rate-hz", "50"],
            capture_output=True,
            text=True,
            timeout=20,
        )
        assert r.returncode == 0
        s.settimeout(1)
        assert s.recv(2048).startswith(b"/tracker/head/pose")
