"""Send a head track to a server at real timing over UDP (OSC or DTrack ASCII).

The pacing uses absolute deadlines (sample k goes out at start + k / rate), so a
late wake-up does not push every later sample back.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pythonosc.osc_message_builder import OscMessageBuilder

logger = logging.getLogger(__name__)

PoseAt = Callable[[float], tuple[NDArray[np.float64], NDArray[np.float64]]]
Encoder = Callable[[int, float, NDArray[np.float64], NDArray[np.float64]], bytes]


def osc_pose_datagram(body: str) -> Encoder:
    """An encoder of ``/tracker/<body>/pose x y z qx qy qz qw`` messages (floats)."""
    address = f"/tracker/{body}/pose"

    def encode(
        _frame: int, _t_s: float, pos_m: NDArray[np.float64], q: NDArray[np.float64]
    ) -> bytes:
        builder = OscMessageBuilder(address=address)
        for v in (*pos_m, *q):
            builder.add_arg(float(v), OscMessageBuilder.ARG_TYPE_FLOAT)
        return builder.build().dgram

    return encode


@dataclass
class SendStats:
    sent: int = 0
    late: int = 0  # samples sent more than one period after their deadline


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
    if not 1.0 <= rate_hz <= 1000.0:
        raise ValueError(f"rate_hz must be in 1..1000, got {rate_hz}")
    stats = stats if stats is not None else SendStats()
    loop = asyncio.get_running_loop()
    transport, _ = await loop.create_datagram_endpoint(_Sink, remote_addr=(host, port))
    period = 1.0 / rate_hz
    start = time.monotonic()
    k = 0
    try:
        while duration_s is None or k * period < duration_s:
            t = k * period
            delay = start + t - time.monotonic()
            if delay > 0:
                await asyncio.sleep(delay)
            elif -delay > period:
                stats.late += 1
            pos, q = pose_at(t)
            transport.sendto(encode(k, t, pos, q))
            stats.sent += 1
            k += 1
    finally:
        transport.close()
    return stats


def dtrack_pose_datagram(body_id: int) -> Encoder:
    """An encoder of DTrack ASCII frames (``fr``, ``ts``, one ``6d`` body) in a Z-up mm room.

    World poses go back through the inverse of the server's ``dtrack-room`` calibration,
    so the server's DTrack edge recovers them.
    """
    from scipy.spatial.transform import Rotation

    from sparring.server.input import dtrack
    from sparring.server.input.calibration import DTRACK_ROOM

    c = DTRACK_ROOM.axes

    def encode(frame: int, t_s: float, pos_m: NDArray[np.float64], q: NDArray[np.float64]) -> bytes:
        pos_mm = c.T @ ((np.asarray(pos_m) - DTRACK_ROOM.offset_m) / DTRACK_ROOM.scale)
        rot = c.T @ Rotation.from_quat(q).as_matrix() @ c
        return dtrack.build_datagram(frame, bodies=[(body_id, 1.0, pos_mm, rot)], ts_s=t_s)

    return encode
