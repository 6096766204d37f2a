"""A pure-Python asyncio VRPN tracker client (TCP only) for addresses like Head0@tcp://host:3883.

It behaves like VRPN's vrpn_Tracker_Remote on a "tcp://" connection: connect, exchange
cookies (major version must match), send our own sender and type descriptions, then read
messages, mapping the server's ids to names through its description messages, and turn
"vrpn_Tracker Pos_Quat" reports from our device into PoseSamples.

TCP only: VRPN's default x-vrpn transport also lobs a UDP connect request and accepts
reports over UDP, and servers send a UDP description (-3) that we ignore; every report
then still arrives over TCP, which is what a "tcp://" VRPN client gets too.

Any protocol violation (wrong cookie or major version, impossible lengths, a message cut by
the disconnect, a stalled body, malformed descriptions) is counted in the RejectCounter
under source "vrpn" and closes the connection; the client reconnects with exponential
back-off, forever, until stop(). Reports for undescribed types, unknown system types,
unmapped sensors or bad poses are counted and skipped without closing.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections.abc import Callable, Mapping

from sparring.server.input import vrpn_wire as wire
from sparring.server.input.calibration import IDENTITY, Calibration
from sparring.server.input.checks import position_problem, unit_quaternion
from sparring.server.input.rejects import RejectCounter
from sparring.server.input.samples import PoseSample
from sparring.server.input.sources import SourceStats

log = logging.getLogger(__name__)

# What a vrpn_Tracker_Remote registers on its connection (the part we use), in order: the
# connection's own control sender and types first, then the device's.
CONTROL_SENDER = "VRPN Control"
CLIENT_TYPES = (
    "VRPN_Connection_Got_First_Connection",
    "VRPN_Connection_Got_Connection",
    "VRPN_Connection_Dropped_Connection",
    "VRPN_Connection_Dropped_Last_Connection",
    "vrpn_Base ping_message",
    "vrpn_Base pong_message",
    wire.POS_QUAT,
    "vrpn_Tracker Velocity",
    "vrpn_Tracker Acceleration",
)
_IGNORED_SYSTEM = (wire.UDP_DESCRIPTION, wire.LOG_DESCRIPTION, wire.DISCONNECT_MESSAGE)


def client_greeting(device: str, now_s: float) -> bytes:
    """Our sender and type descriptions, as a real client sends them after the cookie."""
    sec, usec = int(now_s), int((now_s % 1) * 1e6)
    names = [(wire.SENDER_DESCRIPTION, i, n) for i, n in enumerate((CONTROL_SENDER, device))]
    names += [(wire.TYPE_DESCRIPTION, i, n) for i, n in enumerate(CLIENT_TYPES)]
    return b"".join(
        wire.pack_message(kind, ident, wire.description_payload(name), sec=sec, usec=usec, seq=s)
        for s, (kind, ident, name) in enumerate(names)
    )


class _SessionEndError(Exception):
    """The session ended; reason is the reject key (None for an orderly disconnect)."""

    def __init__(self, reason: str | None, detail: object) -> None:
        super().__init__(detail)
        self.reason = reason


class VrpnTrackerClient:
    """Reads one VRPN tracker device. `await start()` launches the connection task,
    `await stop()` ends it. on_sample(PoseSample) is called per Pos_Quat report of a mapped
    sensor (sensor_bodies, default {0: "head"}); positions and quaternions are mapped by
    calibration (default identity: VRPN servers usually report metres in their own frame).
    """

    def __init__(
        self,
        url: str,
        on_sample: Callable[[PoseSample], object],
        rejects: RejectCounter,
        *,
        sensor_bodies: Mapping[int, str] | None = None,
        calibration: Calibration = IDENTITY,
        clock: Callable[[], float] = time.monotonic,
        backoff_initial_s: float = 0.5,
        backoff_max_s: float = 10.0,
        connect_timeout_s: float = 3.0,
        handshake_timeout_s: float = 3.0,
        body_timeout_s: float = 2.0,
        idle_timeout_s: float | None = None,
        source: str = "vrpn",
    ) -> None:
        self.address = wire.parse_url(url)
        self._on_sample, self._rejects = on_sample, rejects
        self._bodies = dict({0: "head"} if sensor_bodies is None else sensor_bodies)
        self._calibration, self._clock, self.source = calibration, clock, source
        self._backoff = (backoff_initial_s, backoff_max_s)
        self._timeouts = (connect_timeout_s, handshake_timeout_s, body_timeout_s, idle_timeout_s)
        self._task: asyncio.Task[None] | None = None
        self.connected = asyncio.Event()
        self.sessions = 0  # handshakes completed
        self.connect_failures = 0
        a = self.address
        self.stats = SourceStats(f"vrpn {a.device}@{a.host}:{a.port}", "tcp")
        self._warned = False  # this outage was reported (once, at warning level)

    async def start(self) -> None:
        """Start connecting (returns at once; the task reconnects until stop())."""
        if self._task is None:
            self._task = asyncio.get_running_loop().create_task(self._run(), name="vrpn-client")

    async def stop(self) -> None:
        """Close the connection and end the task; safe to call twice."""
        task, self._task = self._task, None
        if task is not None:
            # Python 3.11's wait_for drops a cancellation that meets a connect or a read
            # ending at the same moment; the client then went on (retrying, or reading a
            # live stream) and the server's shutdown waited for it for ever.
            while not task.done():
                task.cancel()
                await asyncio.wait([task], timeout=0.1)
            with contextlib.suppress(asyncio.CancelledError):
                await task
        self.connected.clear()
        self.stats.connected = False

    async def _run(self) -> None:
        initial, maximum = self._backoff
        delay = initial
        while True:
            if await self._connect_once():
                delay = initial  # a good session resets the back-off
            await asyncio.sleep(delay)
            delay = min(delay * 2, maximum)

    async def _connect_once(self) -> bool:
        """One connection attempt and session; True if the handshake completed."""
        host, port = self.address.host, self.address.port
        try:
            reader, writer = await asyncio.wait_for(
                asyncio.open_connection(host, port), self._timeouts[0]
            )
        except (OSError, TimeoutError) as exc:
            self.connect_failures += 1
            self._unreachable(exc)
            return False
        handshook = False
        try:
            await self._handshake(reader, writer)
            handshook = True
            self.sessions += 1
            self.connected.set()
            self.stats.connected = True
            self._warned = False
            log.info("VRPN %s connected", self._name())
            await self._read_messages(reader)
        except _SessionEndError as closed:
            if closed.reason is not None:
                self._reject(closed.reason, closed)
            log.info("VRPN connection to %s:%d closed: %s", host, port, closed)
        finally:
            self.connected.clear()
            self.stats.connected = False
            writer.close()
            with contextlib.suppress(Exception):
                await writer.wait_closed()
        return handshook

    def _name(self) -> str:
        a = self.address
        return f"{a.device}@tcp://{a.host}:{a.port}"

    def _unreachable(self, exc: BaseException) -> None:
        """Once per outage at warning level (the default shows it); each retry at debug."""
        why = str(exc) or f"no answer within {self._timeouts[0]:g} s"
        if self._warned:
            log.debug("VRPN %s still unreachable: %s", self._name(), why)
            return
        self._warned = True
        initial, maximum = self._backoff
        log.warning(
            "VRPN %s unreachable: %s; retrying every %g to %g s",
            self._name(), why, initial, maximum,
        )  # fmt: skip

    async def _read(
        self, reader: asyncio.StreamReader, n: int, timeout: float | None, boundary: bool = False
    ) -> bytes:
        """n bytes or _SessionEndError; a stream ending exactly at a message boundary is orderly."""
        try:
            return await asyncio.wait_for(reader.readexactly(n), timeout)
        except asyncio.IncompleteReadError as exc:
            reason = None if boundary and not exc.partial else "truncated"
            raise _SessionEndError(
                reason, f"stream ended after {len(exc.partial)} of {n} bytes"
            ) from None
        except TimeoutError:
            raise _SessionEndError("stalled", f"no {n} bytes within {timeout} s") from None
        except OSError as exc:
            raise _SessionEndError("disconnected", exc) from None

    async def _handshake(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            writer.write(wire.cookie())
            await writer.drain()
            data = await self._read(reader, wire.COOKIE_SIZE, self._timeouts[1])
            minor = wire.check_cookie(data)
            if minor != wire.MINOR:
                log.debug("VRPN server minor version %d (ours %d)", minor, wire.MINOR)
            writer.write(client_greeting(self.address.device, time.time()))
            await writer.drain()
        except wire.ParseError as exc:
            raise _SessionEndError(exc.reason, exc) from None
        except OSError as exc:
            raise _SessionEndError("disconnected", exc) from None

    async def _read_messages(self, reader: asyncio.StreamReader) -> None:
        senders: dict[int, str] = {}
        types: dict[int, str] = {}
        _, _, body_timeout, idle_timeout = self._timeouts
        while True:
            try:
                data = await self._read(reader, wire.HEADER_SIZE, idle_timeout, boundary=True)
                header = wire.parse_header(data)
            except wire.ParseError as exc:
                raise _SessionEndError(exc.reason, exc) from None
            body = await self._read(reader, header.body_len, body_timeout)
            self.stats.packet(self._clock())
            self._dispatch(header, body[: header.payload_len], senders, types)

    def _dispatch(
        self, header: wire.Header, payload: bytes, senders: dict[int, str], types: dict[int, str]
    ) -> None:
        if header.type in (wire.SENDER_DESCRIPTION, wire.TYPE_DESCRIPTION):
            try:
                ident, name = wire.parse_description(header, payload)
            except wire.ParseError as exc:
                raise _SessionEndError(exc.reason, exc) from None
            (senders if header.type == wire.SENDER_DESCRIPTION else types)[ident] = name
        elif header.type < 0:
            if header.type not in _IGNORED_SYSTEM:
                self._reject("unknown-system-type", f"type {header.type}")
        elif header.type not in types:
            self._reject("undescribed-type", f"type {header.type}")
        elif types[header.type] == wire.POS_QUAT and senders.get(header.sender) == (
            self.address.device
        ):
            self._pos_quat(header, payload)

    def _pos_quat(self, header: wire.Header, payload: bytes) -> None:
        t_s = self._clock()
        try:
            sensor, pos, quat = wire.parse_pos_quat(payload)
        except wire.ParseError as exc:
            self._reject(exc.reason, exc)
            return
        body = self._bodies.get(sensor)
        if body is None:
            self._reject("unmapped-sensor", f"sensor {sensor}")
            return
        unit = unit_quaternion(quat)
        world = self._calibration.positions(pos)
        if unit is None or position_problem(world.tolist()) is not None:
            self._reject("bad-pose", f"pos {pos} quat {quat}")
            return
        quat_world = self._calibration.quaternions(unit)
        sample = PoseSample(body, t_s, world, quat_world, self.source, header.time_s)
        try:
            self._on_sample(sample)
        except Exception as exc:
            self._reject("enqueue-failed", exc)

    def _reject(self, reason: str, detail: object) -> None:
        self._rejects.reject(self.source, reason)
        self.stats.reject()
        log.debug("VRPN reject (%s): %s", reason, detail)
