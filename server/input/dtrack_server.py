"""The DTrack input edge: frames -> world samples (pure), and the UDP endpoint that enqueues.

Bodies are named by configuration (standard 6d ids and hybrid 6di ids are separate id
spaces, as in DTrack). Untracked bodies (6d quality < 0, 6di state 0) are valid input and
skipped silently; tracked bodies whose id has no configured name are skipped and counted as
"unmapped-body" so a wrong id in the config shows up in the stats.
"""

from __future__ import annotations

import asyncio
import logging
import socket
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from sparring.server.input.calibration import DTRACK_ROOM, Calibration
from sparring.server.input.checks import MAX_ABS_M
from sparring.server.input.dtrack import (
    DEFAULT_PORT,
    DTrackBody,
    DTrackFrame,
    DTrackInertial,
    ParseError,
    parse_datagram,
)
from sparring.server.input.rejects import RejectCounter
from sparring.server.input.rotations import matrix_to_quat
from sparring.server.input.samples import MarkersSample, PoseSample
from sparring.server.input.sources import SourceStats

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FrameSamples:
    """What one frame yields: poses of named tracked bodies, the markers (None when the frame
    had no 3d line), how many tracked bodies had no name, and how many fell out of range
    after calibration (|x| > MAX_ABS_M: a wrong offset or scale)."""

    poses: tuple[PoseSample, ...]
    markers: MarkersSample | None
    unmapped: int
    out_of_range: int


def frame_to_samples(
    frame: DTrackFrame,
    *,
    t_s: float,
    body_names: Mapping[int, str],
    inertial_names: Mapping[int, str] | None = None,
    calibration: Calibration = DTRACK_ROOM,
    source: str = "dtrack",
) -> FrameSamples:
    """Convert a parsed frame to world-frame samples (vectorised over its bodies)."""
    inertial_names = inertial_names or {}
    named: list[tuple[str | None, DTrackBody | DTrackInertial]] = [
        (body_names.get(b.id), b) for b in frame.bodies if b.tracked
    ]
    named += [(inertial_names.get(b.id), b) for b in frame.inertial if b.tracked]
    keep = [(name, b) for name, b in named if name is not None]
    poses: list[PoseSample] = []
    out_of_range = 0
    if keep:
        pos = calibration.positions(np.stack([b.pos_mm for _, b in keep]))
        quat = matrix_to_quat(calibration.rotations(np.stack([b.rot for _, b in keep])))
        ok = np.all(np.abs(pos) <= MAX_ABS_M, axis=-1)
        out_of_range = int(np.count_nonzero(~ok))
        poses = [
            PoseSample(name, t_s, pos[i], quat[i], source, frame.tracker_time_s)
            for i, (name, _) in enumerate(keep)
            if ok[i]
        ]
    markers = None
    if frame.has_markers:
        markers = MarkersSample(
            t_s,
            calibration.positions(frame.marker_mm),
            frame.marker_ids,
            frame.marker_quality,
            source,
            frame.tracker_time_s,
        )
    return FrameSamples(tuple(poses), markers, len(named) - len(keep), out_of_range)


class _Protocol(asyncio.DatagramProtocol):
    def __init__(self, edge: DTrackInput) -> None:
        self._edge = edge

    def datagram_received(self, data: bytes, addr: tuple[Any, ...]) -> None:
        self._edge.handle_datagram(data)

    def error_received(self, exc: Exception) -> None:
        log.debug("DTrack socket error: %s", exc)


class DTrackInput:
    """The DTrack UDP input edge. `await start()` binds, `await stop()` closes.

    on_sample(PoseSample) is called per named tracked body per frame, on_markers
    (MarkersSample) per frame with a 3d line (if given). rejects counts bad datagrams under
    source "dtrack". body_names maps 6d ids (default {0: "head"}), inertial_names 6di ids.
    """

    def __init__(
        self,
        on_sample: Callable[[PoseSample], object],
        rejects: RejectCounter,
        *,
        on_markers: Callable[[MarkersSample], object] | None = None,
        host: str = "0.0.0.0",
        port: int = DEFAULT_PORT,
        body_names: Mapping[int, str] | None = None,
        inertial_names: Mapping[int, str] | None = None,
        calibration: Calibration = DTRACK_ROOM,
        clock: Callable[[], float] = time.monotonic,
        source: str = "dtrack",
    ) -> None:
        self._on_sample, self._on_markers = on_sample, on_markers
        self._rejects = rejects
        self._host, self._port = host, port
        self._body_names = dict({0: "head"} if body_names is None else body_names)
        self._inertial_names = dict(inertial_names or {})
        self._calibration = calibration
        self._clock = clock
        self.source = source
        self.last_frame: int | None = None
        self.stats = SourceStats(source, "udp")
        self._transport: asyncio.DatagramTransport | None = None

    async def start(self, sock: socket.socket | None = None) -> tuple[str, int]:
        """Bind (or serve ``sock``, already bound); returns the bound (host, port)."""
        loop = asyncio.get_running_loop()
        where: dict[str, Any] = {"sock": sock} if sock else {"local_addr": (self._host, self._port)}
        transport, _ = await loop.create_datagram_endpoint(lambda: _Protocol(self), **where)
        self._transport = transport
        self.stats.connected = True
        host, port = transport.get_extra_info("sockname")[:2]
        log.info("DTrack input listening on udp %s:%d", host, port)
        return host, port

    async def stop(self) -> None:
        """Close the socket; safe to call twice."""
        if self._transport is not None:
            self._transport.close()
            self._transport = None
        self.stats.connected = False

    def handle_datagram(self, data: bytes) -> None:
        """Parse one datagram and enqueue its samples; bad input is counted, never raised."""
        t_s = self._clock()
        self.stats.packet(t_s)
        try:
            frame = parse_datagram(data)
        except ParseError as exc:
            self._reject("bad-datagram", exc)
            return
        result = frame_to_samples(
            frame,
            t_s=t_s,
            body_names=self._body_names,
            inertial_names=self._inertial_names,
            calibration=self._calibration,
            source=self.source,
        )
        if result.unmapped:
            self._rejects.reject(self.source, "unmapped-body", result.unmapped)
            self.stats.reject(result.unmapped)
        if result.out_of_range:
            self._reject("out-of-range", f"{result.out_of_range} bodies in frame {frame.frame}")
        self.last_frame = frame.frame
        for pose in result.poses:
            self._emit(self._on_sample, pose)
        if result.markers is not None and self._on_markers is not None:
            self._emit(self._on_markers, result.markers)

    def _reject(self, reason: str, detail: object) -> None:
        self._rejects.reject(self.source, reason)
        self.stats.reject()
        log.debug("DTrack reject (%s): %s", reason, detail)

    def _emit(self, callback: Callable[[Any], object], value: object) -> None:
        try:
            callback(value)
        except Exception as exc:
            self._reject("enqueue-failed", exc)
