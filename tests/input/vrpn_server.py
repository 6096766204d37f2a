"""A small asyncio VRPN tracker server for tests: real TCP on loopback, VRPN's bytes.

It is written with struct directly (not with sparring.server.input.vrpn_wire), so the client is
checked against an independent encoding of the same format: 24-byte cookie, 24-byte
big-endian headers (length without padding, sec, usec, sender, type, sequence), payloads
padded to 8 bytes, sender (-1) and type (-2) descriptions, Pos_Quat reports (int32 sensor,
int32 pad, 3 float64 position, 4 float64 quaternion x y z w).

The server names its ids on purpose away from the client's (sender 5 = device, type 9 =
Pos_Quat), sends a UDP description (-3) a TCP-only client must ignore, and records what the
client sends. Misbehaviour is composed by tests with send_raw() and drop_clients(), or by
a different `cookie`.
"""

from __future__ import annotations

import asyncio
import contextlib
import struct

COOKIE = b"vrpn: ver. 07.35  0".ljust(24, b"\0")
HEADER = struct.Struct(">IIIiiI")
POS_QUAT = struct.Struct(">ii3d4d")
DEVICE_SENDER = 5
OTHER_SENDER = 6
POS_QUAT_TYPE = 9
VELOCITY_TYPE = 10


def message(type_id: int, sender: int, payload: bytes, sec: int = 0, usec: int = 0) -> bytes:
    """One VRPN message: header + payload + zero padding to 8 bytes."""
    pad = (-len(payload)) % 8
    return HEADER.pack(24 + len(payload), sec, usec, sender, type_id, 0) + payload + b"\0" * pad


def description(kind: int, ident: int, name: str) -> bytes:
    raw = name.encode() + b"\0"
    return message(kind, ident, struct.pack(">i", len(raw)) + raw)


def pos_quat(
    sensor: int,
    pos: tuple[float, float, float],
    quat: tuple[float, float, float, float],
    sender: int = DEVICE_SENDER,
    sec: int = 0,
    usec: int = 0,
) -> bytes:
    return message(POS_QUAT_TYPE, sender, POS_QUAT.pack(sensor, sensor, *pos, *quat), sec, usec)


def greeting(device: str) -> bytes:
    """What our server sends after the cookie: a UDP description and its names."""
    udp = message(-3, 4500, b"127.0.0.1\0")
    return udp + b"".join(
        [
            description(-1, 0, "VRPN Control"),
            description(-1, DEVICE_SENDER, device),
            description(-1, OTHER_SENDER, "Hand0"),
            description(-2, POS_QUAT_TYPE, "vrpn_Tracker Pos_Quat"),
            description(-2, VELOCITY_TYPE, "vrpn_Tracker Velocity"),
        ]
    )


class VrpnTestServer:
    """Serves one tracker device to any number of clients on 127.0.0.1."""

    def __init__(self, device: str = "Head0", cookie: bytes = COOKIE, send_greeting: bool = True):
        self.device = device
        self.cookie = cookie
        self.send_greeting = send_greeting
        self.received: list[bytes] = []  # everything each client sent, one entry per client
        self.connections = 0
        self._writers: list[asyncio.StreamWriter] = []
        self._server: asyncio.Server | None = None
        self.client_ready = asyncio.Event()  # set when a client's cookie has arrived

    async def start(self, port: int = 0) -> int:
        self._server = await asyncio.start_server(self._serve, "127.0.0.1", port)
        return int(self._server.sockets[0].getsockname()[1])

    async def stop(self) -> None:
        await self.drop_clients()
        if self._server is not None:
            self._server.close()
            await self._server.wait_closed()

    async def drop_clients(self) -> None:
        for writer in self._writers:
            writer.close()
            with contextlib.suppress(Exception):
                await writer.wait_closed()
        self._writers.clear()
        self.client_ready.clear()

    async def send_raw(self, data: bytes) -> None:
        for writer in list(self._writers):
            writer.write(data)
            with contextlib.suppress(ConnectionError):
                await writer.drain()

    async def send_pose(
        self,
        sensor: int,
        pos: tuple[float, float, float],
        quat: tuple[float, float, float, float],
        sec: int = 0,
        usec: int = 0,
    ) -> None:
        await self.send_raw(pos_quat(sensor, pos, quat, sec=sec, usec=usec))

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self.connections += 1
        index = len(self.received)
        self.received.append(b"")
        writer.write(self.cookie)
        if self.send_greeting:
            writer.write(greeting(self.device))
        self._writers.append(writer)
        with contextlib.suppress(ConnectionError):
            await writer.drain()
            while chunk := await reader.read(4096):
                self.received[index] += chunk
                if len(self.received[index]) >= 24:
                    self.client_ready.set()
