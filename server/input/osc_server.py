"""OSC over UDP: python-osc's asyncio server, routing messages to osc_parse and enqueueing.

Built on python-osc's AsyncIOOSCUDPServer and Dispatcher, with two changes that matter for a
real-time loop:

- Dispatcher(strict_timing=False): python-osc's default sleeps on the receive path until a
  bundle's future timetag; here every message is handled on arrival (t_s is arrival time).
- Our own datagram protocol: python-osc's swallows its ParseError silently and lets other
  decoding errors (bad UTF-8, deep bundle nesting) escape as tracebacks from the event loop.
  Ours decodes each datagram once, counts every failure in the RejectCounter, and then calls
  the dispatcher's handlers itself (no sleeping, no replies to the sender).

Poses are accepted from any address (trackers live on the LAN). Commands (/fighter/order,
/fighter/character) only from `command_networks` (default loopback 127.0.0.0/8 and ::1);
others are rejected and counted. Handlers only parse and call the given callbacks; an
exception from a callback is counted, never propagated into the event loop.
"""

from __future__ import annotations

import asyncio
import ipaddress
import logging
import socket
import struct
import time
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from pythonosc import osc_packet
from pythonosc.dispatcher import Dispatcher, Handler
from pythonosc.osc_server import AsyncIOOSCUDPServer

from sparring.server.input import osc_parse
from sparring.server.input.calibration import DTRACK_ROOM, IDENTITY, Calibration
from sparring.server.input.osc_parse import ParseError, QuatOrder
from sparring.server.input.rejects import RejectCounter
from sparring.server.input.samples import Command, PoseSample
from sparring.server.input.sources import SourceStats

log = logging.getLogger(__name__)

DEFAULT_PORT = 9000
DEFAULT_COMMAND_NETWORKS = ("127.0.0.0/8", "::1/128")
# Our messages are tens of bytes and a bundle of many bodies a few hundred; python-osc scans
# strings byte by byte in Python, so large datagrams are refused before it sees them.
MAX_DATAGRAM = 8192
MAX_ADDRESS = 256
MAX_CACHED_ADDRESSES = 256
MAX_BUNDLE_DEPTH = 4
_BUNDLE = b"#bundle\0"
_BUNDLE_HEADER = 16  # "#bundle\0" and the 8-byte timetag
_I32 = struct.Struct(">i")
_SUPPORTED_TAGS = frozenset(b"ihfdsbrmtTFN[]")

Network = ipaddress.IPv4Network | ipaddress.IPv6Network


def precheck(data: bytes) -> str | None:
    """A reject reason for datagrams we refuse before python-osc decodes them, else None.

    python-osc loops forever on a bundle element with a negative size, recurses without
    limit on nested bundles, logs a WARNING per unknown type tag or non-message bundle
    element, and scans strings byte by byte in Python. So we check the structure first with
    C-speed bytes operations: size, element sizes, nesting depth, an address NUL within
    MAX_ADDRESS bytes and known type tags. Anything else is left to python-osc.
    """
    if len(data) > MAX_DATAGRAM:
        return "oversize"
    if data.startswith(_BUNDLE):
        return _bundle_problem(data, 1)
    if data[:1] == b"/":
        return _message_problem(data)
    return None  # garbage: python-osc's ParseError, counted by the protocol


def _message_problem(data: bytes) -> str | None:
    end = data.find(b"\0", 0, MAX_ADDRESS)
    if end < 0:
        return "garbage"
    start = (end // 4 + 1) * 4
    if data[start : start + 1] != b",":
        return None
    tag_end = data.find(b"\0", start)
    tags = data[start + 1 : tag_end if tag_end >= 0 else len(data)]
    return None if _SUPPORTED_TAGS.issuperset(tags) else "unsupported-type-tag"


def _bundle_problem(data: bytes, depth: int) -> str | None:
    if depth > MAX_BUNDLE_DEPTH or len(data) < _BUNDLE_HEADER:
        return "garbage"
    index = _BUNDLE_HEADER
    while index < len(data):
        if index + 4 > len(data):
            return "garbage"
        (size,) = _I32.unpack_from(data, index)
        index += 4
        if size <= 0 or size % 4 or index + size > len(data):
            return "garbage"
        element = data[index : index + size]
        index += size
        if element.startswith(_BUNDLE):
            problem = _bundle_problem(element, depth + 1)
        elif element[:1] == b"/":
            problem = _message_problem(element)
        else:
            problem = "garbage"
        if problem is not None:
            return problem
    return None


class _Protocol(AsyncIOOSCUDPServer._OSCProtocolFactory):
    """Decodes each datagram once, counts failures, runs handlers; never raises."""

    def __init__(self, edge: OscInput) -> None:
        super().__init__(edge.dispatcher)
        self._edge = edge
        # python-osc compiles a regex and scans every mapping per message; the mapping is
        # fixed once serving, so plain addresses (the 300 Hz head stream) are looked up once.
        self._handlers: dict[str, list[Handler]] = {}

    def _handlers_for(self, address: str) -> list[Handler]:
        handlers = self._handlers.get(address)
        if handlers is None:
            handlers = list(self.dispatcher.handlers_for_address(address))
            if len(self._handlers) < MAX_CACHED_ADDRESSES and not osc_parse.has_pattern(address):
                self._handlers[address] = handlers
        return handlers

    def datagram_received(self, data: bytes, client_address: tuple[Any, ...]) -> None:
        edge = self._edge
        edge.arrival_s = edge.clock()
        edge.stats.packet(edge.arrival_s)
        reason = precheck(data)
        if reason is not None:
            edge.reject(reason, "datagram refused")
            return
        try:
            packet = osc_packet.OscPacket(data)
        except Exception as exc:  # python-osc raises more than its ParseError on garbage
            edge.reject("garbage", exc)
            return
        if not packet.messages:
            edge.reject("empty-bundle", "bundle without messages")
        for timed in packet.messages:
            for handler in self._handlers_for(timed.message.address):
                try:
                    handler.invoke(client_address, timed.message)
                except Exception as exc:  # a bug in a handler must not stop the loop
                    edge.reject("handler-error", exc)

    def error_received(self, exc: Exception) -> None:
        log.debug("OSC socket error: %s", exc)


class _Server(AsyncIOOSCUDPServer):
    """python-osc's asyncio server with our protocol in place of its own."""

    def __init__(self, address: tuple[str, int], edge: OscInput) -> None:
        loop = asyncio.get_running_loop()
        super().__init__(address, edge.dispatcher, loop)  # type: ignore[arg-type]
        self._edge = edge

    def create_serve_endpoint(self, sock: socket.socket | None = None) -> Any:
        where: dict[str, Any] = {"sock": sock} if sock else {"local_addr": self._server_address}
        return self._loop.create_datagram_endpoint(lambda: _Protocol(self._edge), **where)


class OscInput:
    """The OSC input edge. `await start()` binds the UDP port, `await stop()` closes it.

    on_sample(PoseSample) and on_command(OrderCommand | CharacterCommand) are called from
    the event loop for each valid message; rejects counts the rest under source "osc".
    clock gives t_s (pass the server's monotonic clock). dtrack_bodies maps /dtrack/6d ids
    to body names.
    """

    def __init__(
        self,
        on_sample: Callable[[PoseSample], object],
        on_command: Callable[[Command], object],
        rejects: RejectCounter,
        *,
        host: str = "0.0.0.0",
        port: int = DEFAULT_PORT,
        quat_order: QuatOrder = "xyzw",
        calibration: Calibration = IDENTITY,
        dtrack_calibration: Calibration = DTRACK_ROOM,
        dtrack_bodies: Mapping[int, str] | None = None,
        command_networks: Iterable[str] = DEFAULT_COMMAND_NETWORKS,
        clock: Callable[[], float] = time.monotonic,
        source: str = "osc",
    ) -> None:
        if quat_order not in ("xyzw", "wxyz"):
            raise ValueError(f"quat_order must be 'xyzw' or 'wxyz', got {quat_order!r}")
        self._on_sample = on_sample
        self._on_command = on_command
        self._rejects = rejects
        self._host, self._port = host, port
        self._quat_order: QuatOrder = quat_order
        self._calibration = calibration
        self._dtrack_calibration = dtrack_calibration
        self._dtrack_bodies = dict({0: "head"} if dtrack_bodies is None else dtrack_bodies)
        self._networks: tuple[Network, ...] = tuple(
            ipaddress.ip_network(n) for n in command_networks
        )
        self._allowed_cache: dict[str, bool] = {}
        self.clock = clock
        self.source = source
        self.arrival_s = 0.0
        self.stats = SourceStats(source, "udp")
        self._transport: asyncio.BaseTransport | None = None
        self.dispatcher = self._make_dispatcher()

    def _make_dispatcher(self) -> Dispatcher:
        dispatcher = Dispatcher(strict_timing=False)
        dispatcher.map(osc_parse.POSE_ADDRESS_PATTERN, self._pose, needs_reply_address=True)
        dispatcher.map(osc_parse.DTRACK_6D_ADDRESS, self._dtrack6d, needs_reply_address=True)
        dispatcher.map(osc_parse.ORDER_ADDRESS, self._order, needs_reply_address=True)
        dispatcher.map(osc_parse.CHARACTER_ADDRESS, self._character, needs_reply_address=True)
        dispatcher.set_default_handler(self._unknown, needs_reply_address=True)
        return dispatcher

    async def start(self, sock: socket.socket | None = None) -> tuple[str, int]:
        """Bind (or serve ``sock``, already bound); returns the bound (host, port)."""
        server = _Server((self._host, self._port), self)
        transport, _ = await server.create_serve_endpoint(sock)
        self._transport = transport
        self.stats.connected = True
        host, port = transport.get_extra_info("sockname")[:2]
        log.info("OSC input listening on udp %s:%d", host, port)
        return host, port

    async def stop(self) -> None:
        """Close the socket; safe to call twice."""
        if self._transport is not None:
            self._transport.close()
            self._transport = None
        self.stats.connected = False

    def reject(self, reason: str, detail: object) -> None:
        """Count one rejected input and log it at DEBUG."""
        self._rejects.reject(self.source, reason)
        self.stats.reject()
        log.debug("OSC reject (%s): %s", reason, detail)

    def _emit(self, callback: Callable[[Any], object], value: object) -> None:
        try:
            callback(value)
        except Exception as exc:
            self.reject("enqueue-failed", exc)

    def _pose(self, client: tuple[Any, ...], address: str, *args: object) -> None:
        if osc_parse.has_pattern(address):
            self.reject("pattern-address", address[:80])
            return
        try:
            sample = osc_parse.parse_pose(
                address,
                args,
                t_s=self.arrival_s,
                source=self.source,
                quat_order=self._quat_order,
                calibration=self._calibration,
            )
        except ParseError as exc:
            self.reject("bad-pose", exc)
            return
        self._emit(self._on_sample, sample)

    def _dtrack6d(self, client: tuple[Any, ...], address: str, *args: object) -> None:
        try:
            sample = osc_parse.parse_dtrack6d(
                args,
                t_s=self.arrival_s,
                source=self.source,
                body_names=self._dtrack_bodies,
                calibration=self._dtrack_calibration,
            )
        except ParseError as exc:
            self.reject("bad-dtrack6d", exc)
            return
        self._emit(self._on_sample, sample)

    def _order(self, client: tuple[Any, ...], address: str, *args: object) -> None:
        if self._command_allowed(client, address):
            try:
                command = osc_parse.parse_order(args, source=f"{self.source}:{client[0]}")
            except ParseError as exc:
                self.reject("bad-order", exc)
                return
            self._emit(self._on_command, command)

    def _character(self, client: tuple[Any, ...], address: str, *args: object) -> None:
        if self._command_allowed(client, address):
            try:
                command = osc_parse.parse_character(args, source=f"{self.source}:{client[0]}")
            except ParseError as exc:
                self.reject("bad-character", exc)
                return
            self._emit(self._on_command, command)

    def _unknown(self, client: tuple[Any, ...], address: str, *args: object) -> None:
        self.reject("unknown-address", address[:80])

    def _command_allowed(self, client: tuple[Any, ...], address: str) -> bool:
        if osc_parse.has_pattern(address):
            self.reject("pattern-address", address[:80])
            return False
        host = str(client[0])
        allowed = self._allowed_cache.get(host)
        if allowed is None:
            allowed = self._host_allowed(host)
            if len(self._allowed_cache) < 1024:  # bounded: spoofed floods of sources
                self._allowed_cache[host] = allowed
        if not allowed:
            self.reject("command-not-allowed", host)
        return allowed

    def _host_allowed(self, host: str) -> bool:
        try:
            ip = ipaddress.ip_address(host.split("%", 1)[0])
        except ValueError:
            return False
        if isinstance(ip, ipaddress.IPv6Address) and ip.ipv4_mapped is not None:
            ip = ip.ipv4_mapped
        return any(ip in net for net in self._networks)
