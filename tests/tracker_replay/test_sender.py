"""Several bodies a sample: the attacker's OSC bundle and DTrack frame, decoded by the server's
own OSC edge (a real socket) and DTrack parser, give back the same world poses."""

from __future__ import annotations

import asyncio
import socket
import time

import numpy as np

from sparring.clients.tracker_replay import sender
from sparring.clients.tracker_replay.attacker import BODIES, Attacker, Settings
from sparring.server.input import dtrack
from sparring.server.input.calibration import DTRACK_ROOM
from sparring.server.input.dtrack_server import frame_to_samples
from sparring.server.input.osc_server import OscInput
from sparring.server.input.rejects import RejectCounter
from sparring.server.input.samples import PoseSample
from tests.tracker_replay.test_replay_tool import _receive

FIGHTER = np.array([0.1, 1.46, 0.7])


def attack_samples(times_s: list[float]) -> list[sender.Poses]:
    """The attacker's bodies at these times (mid-punch ones among them)."""
    a = Attacker(Settings(seed=0, speed_m_s=8.0), lambda _t: FIGHTER)
    return [a.poses_at(t) for t in times_s]


def assert_same_poses(got: dict[str, PoseSample], sent: sender.Poses) -> None:
    assert set(got) == set(sent)
    for body, (pos, q) in sent.items():
        np.testing.assert_allclose(got[body].pos_m, pos, atol=1e-4)
        assert abs(abs(float(got[body].quat @ q)) - 1.0) < 1e-6, body  # same rotation (+-q)


def osc_server_receives(datagrams: list[bytes]) -> list[PoseSample]:
    """What the server's OSC edge makes of these datagrams, sent over a loopback socket."""

    async def go() -> list[PoseSample]:
        samples: list[PoseSample] = []
        rejects = RejectCounter()
        edge = OscInput(samples.append, lambda _c: None, rejects, host="127.0.0.1", port=0)
        host, port = await edge.start()
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for data in datagrams:
                s.sendto(data, (host, port))
        for _ in range(100):
            await asyncio.sleep(0.01)
            if len(samples) == len(BODIES) * len(datagrams):
                break
        await edge.stop()
        assert rejects.snapshot() == {}
        return samples

    return asyncio.run(go())


def test_an_osc_bundle_carries_every_body_to_the_server_edge() -> None:
    sent = attack_samples([0.5, 1.02, 1.08, 1.15])
    encode = sender.osc_bodies_datagram()
    datagrams = [encode(k, 0.0, poses) for k, poses in enumerate(sent)]
    assert all(d.startswith(b"#bundle\0") for d in datagrams)
    samples = osc_server_receives(datagrams)
    assert len(samples) == len(BODIES) * len(sent)
    for k, poses in enumerate(sent):  # one datagram at a time, its bodies in order
        batch = samples[len(BODIES) * k : len(BODIES) * (k + 1)]
        assert [s.body for s in batch] == list(poses)
        assert_same_poses({s.body: s for s in batch}, poses)


def test_a_dtrack_frame_carries_every_body_by_its_id() -> None:
    ids = {"head": 4, "hand_left": 0, "hand_right": 7}
    encode = sender.dtrack_bodies_datagram(ids)
    for k, poses in enumerate(attack_samples([0.3, 1.05, 1.1, 1.2])):
        frame = dtrack.parse_datagram(encode(k, k / 120, poses))
        assert frame.frame == k and [b.id for b in frame.bodies] == [4, 0, 7]
        samples = frame_to_samples(
            frame,
            t_s=0.0,
            body_names={i: name for name, i in ids.items()},
            calibration=DTRACK_ROOM,
            source="dtrack",
        )
        assert samples.unmapped == 0 and samples.out_of_range == 0
        assert_same_poses({s.body: s for s in samples.poses}, poses)


def test_a_dtrack_frame_leaves_out_bodies_without_an_id() -> None:
    poses = attack_samples([1.1])[0]
    frame = dtrack.parse_datagram(sender.dtrack_bodies_datagram({"head": 0})(3, 0.0, poses))
    assert [b.id for b in frame.bodies] == [0]


def test_the_send_loop_says_when_it_started() -> None:
    stats = sender.SendStats()
    seen: list[float | None] = []
    clock: list[float] = []

    def datagram_at(k: int, t_s: float) -> bytes:
        seen.append(stats.start_mono_s)  # known from sample 0 on
        return f"{k} {t_s}".encode()

    async def send(port: int) -> sender.SendStats:
        clock.append(time.monotonic())
        await sender.send_datagrams(
            "127.0.0.1", port, datagram_at, rate_hz=100.0, duration_s=0.1, stats=stats
        )
        clock.append(time.monotonic())
        return stats

    got = _receive(10, send)
    assert got[3] == b"3 0.03" and seen == [stats.start_mono_s] * 10
    assert stats.start_mono_s is not None and clock[0] <= stats.start_mono_s <= clock[1] - 0.09
