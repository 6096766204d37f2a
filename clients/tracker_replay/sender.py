"""Send tracked bodies to a server at real timing over UDP (OSC or DTrack ASCII).

One body (the head) or several (head and hands) a sample: OSC sends a plain
``/tracker/<body>/pose`` message for one body and a bundle of them for several; DTrack
sends one datagram with a ``6d`` line holding every body. The pacing uses absolute
deadlines (sample k goes out at start + k / rate), so a late wake-up does not push every
later sample back.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
from pythonosc.osc_message import OscMessage
from pythonosc.osc_message_builder import OscMessageBuilder

logger = logging.getLogger(__name__)

PoseAt = Callable[[float], tuple[NDArray[np.float64], NDArray[np.float64]]]
Encoder = Callable[[int, float, NDArray[np.float64], NDArray[np.float64]], bytes]
#: Bodies by name, each (position (3,) world m, rotation (4,) x,y,z,w).
Poses = Mapping[str, tuple[NDArray[np.float64], NDArray[np.float64]]]
BodiesEncoder = Callable[[int, float, Poses], bytes]


def _osc_pose(body: str, pos_m: NDArray[np.float64], q: NDArray[np.float64]) -> OscMessage:
    builder = OscMessageBuilder(address=f"/tracker/{body}/pose")
    for v in (*pos_m, *q):
        builder.add_arg(float(v), OscMessageBuilder.ARG_TYPE_FLOAT)
    return builder.build()


def osc_pose_datagram(body: str) -> Encoder:
    """An encoder of ``/tracker/<body>/pose x y z qx qy qz qw`` messages (floats)."""

    def encode(
        _frame: int, _t_s: float, pos_m: NDArray[np.float64], q: NDArray[np.float64]
    ) -> bytes:
        return _osc_pose(body, pos_m, q).dgram

    return encode


def osc_bodies_datagram() -> BodiesEncoder:
    """An encoder of one OSC bundle (time tag "immediately") holding a
    ``/tracker/<body>/pose`` message per body, so the bodies of a sample arrive together."""

    def encode(_frame: int, _t_s: float, poses: Poses) -> bytes:
        bundle = OscBundleBuilder(IMMEDIATELY)
        for body, (pos_m, q) in poses.items():
            bundle.add_content(_osc_pose(body, pos_m, q))
        return bundle.build().dgram

    return encode


@dataclass
class SendStats:
    sent: int = 0
    late: int = 0  # samples sent more than one period after their deadline
    start_mono_s: float | None = None  # time.monotonic() of sample 0's deadline (t = 0)
    start_wall_s: float | None = None  # time.time() at the same moment


class _Sink(asyncio.DatagramProtocol):
    def error_received(self, exc: Exception) -> None:
        # A closed port on loopback answers ICMP; the replay goes on regardless.
        logger.debug("replay datagram refused: %s", exc)


async def send_track(
    host: str,
    port: int,
    pose_at: PoseAt,
    encode: Encoder,
    *,
    rate_hz: float,
    duration_s: float | None = None,
    stats: SendStats | None = None,
) -> SendStats:
    """Send ``pose_at(t)`` every 1/``rate_hz`` s until ``duration_s`` (None: until cancelled)."""
    return await send_datagrams(
        host,
        port,
        lambda k, t: encode(k, t, *pose_at(t)),
        rate_hz=rate_hz,
        duration_s=duration_s,
        stats=stats,
    )


async def send_datagrams(
    host: str,
    port: int,
    datagram_at: Callable[[int, float], bytes],
    *,
    rate_hz: float,
    duration_s: float | None = None,
    stats: SendStats | None = None,
) -> SendStats:
    """Send ``datagram_at(k, t)`` (sample k, t = k / ``rate_hz`` s) at real timing until
    ``duration_s`` (None: until cancelled). ``stats`` is updated as it goes, its start
    times set before the first sample, so a caller can put replay times on the clock."""
    if not 1.0 <= rate_hz <= 1000.0:
        raise ValueError(f"rate_hz must be in 1..1000, got {rate_hz}")
    stats = stats if stats is not None else SendStats()
    loop = asyncio.get_running_loop()
    transport, _ = await loop.create_datagram_endpoint(_Sink, remote_addr=(host, port))
    period = 1.0 / rate_hz
    start = time.monotonic()
    stats.start_mono_s, stats.start_wall_s = start, time.time()
    k = 0
    try:
        while duration_s is None or k * period < duration_s:
            t = k * period
            delay = start + t - time.monotonic()
            if delay > 0:
                await asyncio.sleep(delay)
            elif -delay > period:
                stats.late += 1
            transport.sendto(datagram_at(k, t))
            stats.sent += 1
            k += 1
    finally:
        transport.close()
    return stats


def dtrack_pose_datagram(body_id: int) -> Encoder:
    """An encoder of DTrack ASCII frames (``fr``, ``ts``, one ``6d`` body) in a Z-up mm room."""
    bodies = dtrack_bodies_datagram({"body": body_id})

    def encode(frame: int, t_s: float, pos_m: NDArray[np.float64], q: NDArray[np.float64]) -> bytes:
        return bodies(frame, t_s, {"body": (pos_m, q)})

    return encode


def dtrack_bodies_datagram(ids: Mapping[str, int]) -> BodiesEncoder:
    """An encoder of DTrack ASCII frames (``fr``, ``ts``, a ``6d`` line with a body per name
    in ``ids``, by its id) in a Z-up mm room; bodies not in ``ids`` are left out.

    World poses go back through the inverse of the server's ``dtrack-room`` calibration,
    so the server's DTrack edge recovers them.
    """
    from scipy.spatial.transform import Rotation

    from sparring.server.input import dtrack
    from sparring.server.input.calibration import DTRACK_ROOM

    c = DTRACK_ROOM.axes

    def room(pos_m: NDArray[np.float64], q: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
        pos_mm = c.T @ ((np.asarray(pos_m) - DTRACK_ROOM.offset_m) / DTRACK_ROOM.scale)
        return pos_mm, c.T @ Rotation.from_quat(q).as_matrix() @ c

    def encode(frame: int, t_s: float, poses: Poses) -> bytes:
        bodies = [(ids[name], 1.0, *room(*pose)) for name, pose in poses.items() if name in ids]
        return dtrack.build_datagram(frame, bodies=bodies, ts_s=t_s)

    return encode
