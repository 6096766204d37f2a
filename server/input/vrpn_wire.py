"""VRPN's TCP wire format (pure): cookie, message headers, descriptions, tracker reports.

Written from the behaviour of VRPN's vrpn_Connection.C and vrpn_Tracker.C (version 07.35):

- Cookie: each side first sends 24 bytes, "vrpn: ver. 07.35" (16 bytes), two spaces, the
  remote log mode as one digit ('0'..'3'), then NUL padding. A peer compares everything up
  to the last '.', so the major version ("07") must match; any minor version is accepted.
- Message: a 24-byte big-endian header (uint32 length = 24 + payload length, without the
  padding; uint32 seconds; uint32 microseconds; int32 sender id; int32 type id; uint32
  sequence number, which VRPN only writes for packet sniffers), then the payload padded
  with zeros to a multiple of 8 bytes.
- Negative type ids are system messages: -1 describes a sender and -2 a type (the header's
  sender field holds the id being named; the payload is an int32 name length counting the
  NUL, then the name and its NUL), -3 a UDP port, -4 logging, -5 a disconnect. Names are
  at most 100 bytes (VRPN's cName). Ids are per direction: each side names its own.
- "vrpn_Tracker Pos_Quat" payload (64 bytes): int32 sensor, 4 bytes of padding (VRPN writes
  the sensor again), 3 float64 position (metres), 4 float64 quaternion x, y, z, w.
"""

from __future__ import annotations

import math
import re
import struct
from dataclasses import dataclass

MAGIC_PREFIX = b"vrpn: ver. "
MAJOR = 7
MINOR = 35
COOKIE_SIZE = 24
ALIGN = 8
HEADER = struct.Struct(">IIIiiI")
HEADER_SIZE = HEADER.size  # 24
MAX_PAYLOAD = 64000  # VRPN's own TCP buffer size: a longer claimed length is a lie
MAX_NAME = 100
MAX_ID = 2000  # VRPN's translation tables hold 2000 senders and types

SENDER_DESCRIPTION = -1
TYPE_DESCRIPTION = -2
UDP_DESCRIPTION = -3
LOG_DESCRIPTION = -4
DISCONNECT_MESSAGE = -5

POS_QUAT = "vrpn_Tracker Pos_Quat"
POS_QUAT_STRUCT = struct.Struct(">ii3d4d")  # 64 bytes
DEFAULT_PORT = 3883

_DESCRIPTION_LEN = struct.Struct(">i")


class ParseError(ValueError):
    """Bytes that are not valid VRPN; reason is a short reject-counter key."""

    def __init__(self, message: str, reason: str = "bad-message") -> None:
        super().__init__(message)
        self.reason = reason


def padded(length: int) -> int:
    """length rounded up to VRPN's 8-byte alignment."""
    return (length + ALIGN - 1) // ALIGN * ALIGN


# ---------------------------------------------------------------- cookie


def cookie(minor: int = MINOR, log_mode: int = 0, major: int = MAJOR) -> bytes:
    """The 24-byte cookie VRPN sends first, e.g. b"vrpn: ver. 07.35  0" + NUL padding."""
    text = MAGIC_PREFIX + b"%02d.%02d  %d" % (major, minor, log_mode)
    return text.ljust(COOKIE_SIZE, b"\0")


def check_cookie(data: bytes) -> int:
    """The peer's minor version; ParseError ("bad-cookie" or "major-version") otherwise."""
    if len(data) != COOKIE_SIZE or not data.startswith(MAGIC_PREFIX):
        raise ParseError(f"not a VRPN cookie: {data[:24]!r}", "bad-cookie")
    match = re.fullmatch(rb"(\d\d)\.(\d\d)  ([0-3])\0*", data[len(MAGIC_PREFIX) :])
    if match is None:
        raise ParseError(f"malformed VRPN cookie: {data!r}", "bad-cookie")
    if int(match.group(1)) != MAJOR:
        raise ParseError(f"VRPN major version {int(match.group(1))}, need {MAJOR}", "major-version")
    return int(match.group(2))


# ---------------------------------------------------------------- messages


@dataclass(frozen=True)
class Header:
    """A message header; payload_len excludes padding, body_len includes it."""

    length: int
    sec: int
    usec: int
    sender: int
    type: int
    seq: int

    @property
    def payload_len(self) -> int:
        return self.length - HEADER_SIZE

    @property
    def body_len(self) -> int:
        return padded(self.payload_len)

    @property
    def time_s(self) -> float:
        return self.sec + self.usec * 1e-6


def parse_header(data: bytes) -> Header:
    """24 bytes -> Header; ParseError ("bad-length") if the length field cannot be true."""
    if len(data) != HEADER_SIZE:
        raise ParseError(f"header needs {HEADER_SIZE} bytes, got {len(data)}", "truncated")
    header = Header(*HEADER.unpack(data))
    if not HEADER_SIZE <= header.length <= HEADER_SIZE + MAX_PAYLOAD:
        raise ParseError(f"message length {header.length} is impossible", "bad-length")
    return header


def pack_message(
    type_id: int, sender: int, payload: bytes, *, sec: int = 0, usec: int = 0, seq: int = 0
) -> bytes:
    """One message: header, payload, zero padding to 8 bytes."""
    header = HEADER.pack(HEADER_SIZE + len(payload), sec, usec, sender, type_id, seq)
    return header + payload + b"\0" * (padded(len(payload)) - len(payload))


def description_payload(name: str) -> bytes:
    """Payload of a sender or type description: int32 length (with NUL), name, NUL."""
    raw = name.encode("ascii")
    if not 0 < len(raw) < MAX_NAME:
        raise ValueError(f"VRPN names are 1..{MAX_NAME - 1} ASCII bytes, got {name!r}")
    return _DESCRIPTION_LEN.pack(len(raw) + 1) + raw + b"\0"


def parse_description(header: Header, payload: bytes) -> tuple[int, str]:
    """A sender/type description -> (id described, name); ParseError ("bad-description")."""
    if not 0 <= header.sender < MAX_ID:
        raise ParseError(f"described id {header.sender} out of range", "bad-description")
    if len(payload) < _DESCRIPTION_LEN.size:
        raise ParseError("description shorter than its length field", "bad-description")
    (length,) = _DESCRIPTION_LEN.unpack_from(payload)
    if not 1 <= length <= MAX_NAME or len(payload) < _DESCRIPTION_LEN.size + length:
        raise ParseError(f"description name length {length} is impossible", "bad-description")
    raw = payload[_DESCRIPTION_LEN.size : _DESCRIPTION_LEN.size + length].rstrip(b"\0")
    try:
        name = raw.decode("ascii")
    except UnicodeDecodeError:
        raise ParseError("description name is not ASCII", "bad-description") from None
    if not name or "\0" in name:
        raise ParseError("description name is empty or has a NUL inside", "bad-description")
    return header.sender, name


def pos_quat_payload(
    sensor: int, pos_m: tuple[float, float, float], quat: tuple[float, float, float, float]
) -> bytes:
    """A Pos_Quat payload as vrpn_Tracker writes it (the padding repeats the sensor)."""
    return POS_QUAT_STRUCT.pack(sensor, sensor, *pos_m, *quat)


def parse_pos_quat(payload: bytes) -> tuple[int, tuple[float, ...], tuple[float, ...]]:
    """Pos_Quat payload -> (sensor, (x, y, z) m, (qx, qy, qz, qw)); ParseError if short."""
    if len(payload) < POS_QUAT_STRUCT.size:
        raise ParseError(f"Pos_Quat payload of {len(payload)} bytes, needs 64", "short-payload")
    values = POS_QUAT_STRUCT.unpack_from(payload)
    if not all(math.isfinite(v) for v in values[2:]):
        raise ParseError("Pos_Quat has non-finite values", "bad-pose")
    return values[0], values[2:5], values[5:9]


# ---------------------------------------------------------------- addresses


@dataclass(frozen=True)
class VrpnAddress:
    """device@host:port, as in "Head0@tcp://tracker.local:3883"."""

    device: str
    host: str
    port: int = DEFAULT_PORT


_URL = re.compile(
    r"(?P<device>[^@\s]+)@(?:(?P<scheme>tcp|x-vrpn)://)?"
    r"(?:\[(?P<ipv6>[0-9A-Fa-f:.]+)\]|(?P<host>[^\s:/\[\]@]+))(?::(?P<port>\d{1,5}))?/?"
)


def parse_url(url: str) -> VrpnAddress:
    """ "Head0@tcp://host:3883", "Head0@host", "Head0@[::1]:3883", ... -> VrpnAddress.

    ValueError for anything else. The scheme x-vrpn (VRPN's default, TCP plus UDP) is
    accepted, but this client always speaks TCP only.
    """
    match = _URL.fullmatch(url.strip())
    if match is None:
        raise ValueError(f"not a VRPN device address: {url!r} (expected Device@tcp://host:port)")
    port = int(match.group("port") or DEFAULT_PORT)
    if not 0 < port < 65536:
        raise ValueError(f"port {port} out of range in {url!r}")
    return VrpnAddress(match.group("device"), match.group("ipv6") or match.group("host"), port)
