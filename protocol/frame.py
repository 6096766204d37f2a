"""Binary frame codec (protocol version 1): one frame per server tick, little-endian.

Layout (byte offsets; every float32 array starts on a multiple of 4, the float64 on 8, so a
JavaScript client can view the buffer with Float32Array/DataView without copies):

    header (64 bytes)
      0  4s   magic b"SPRF"
      4  u16  protocol version (1)
      6  u16  fighter count N
      8  u32  frame id (increasing, wraps at 2**32)
     12  u8   tracking status (TrackingStatus)
     13  u8   flags: bit 0 head valid, bit 1 target valid, other bits 0
     14  u16  reserved, 0
     16  f64  server time, seconds since server start (monotonic)
     24  f32x3 head position (world metres)
     36  f32x4 head rotation quaternion x, y, z, w (world)
     52  f32x3 frozen target position (world metres)
    then N fighter blocks, each 20 + 16*J bytes
      +0  u16  fighter id
      +2  u8   state code (FighterState)
      +3  u8   reserved, 0
      +4  u16  character generation counter
      +6  u16  joint count J (>= 1)
      +8  f32x3 root position (world metres)
     +20  f32xJx4 joint local rotations x, y, z, w (the root's is world)

The frame's length is exactly the sum of these; anything else is a ParseError. See README.md.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

import numpy as np
import numpy.typing as npt

MAGIC = b"SPRF"
VERSION = 1
HEADER = struct.Struct("<4sHHIBBHd3f4f3f")
FIGHTER_HEADER = struct.Struct("<HBBHH3f")
HEADER_BYTES = HEADER.size  # 64
FIGHTER_HEADER_BYTES = FIGHTER_HEADER.size  # 20
JOINT_BYTES = 16
FLAG_HEAD_VALID = 0x01
FLAG_TARGET_VALID = 0x02
_F32 = np.dtype("<f4")

# Fields accept any float array (and are stored as little-endian float32 after __post_init__).
FloatArray = npt.NDArray[np.floating[Any]]


class ParseError(ValueError):
    """The bytes are not a valid version-1 frame; the message says what is wrong."""


class UnsupportedVersionError(ParseError):
    """The frame carries a protocol version this codec does not speak (clients must reject)."""


class TrackingStatus(IntEnum):
    """Head tracking status (u8 at offset 12)."""

    LOST = 0  # no fresh head pose: the head fields hold the last known pose or nothing
    OK = 1


class FighterState(IntEnum):
    """What a fighter is doing (u8 at fighter offset +2)."""

    GUARD = 0  # resting guard stance, in place
    MOVING = 1  # stepping / repositioning toward or around the user
    STRIKING = 2  # a kick or punch on its way to the frozen target
    RETRACTING = 3  # the strike is over, limb returning to guard
    HOLDING = 4  # pose held still (at contact, or paused by the supervisor)
    DEFENDING = 5  # blocking, slipping or ducking an incoming strike of the user's


_STATE_CODES = frozenset(int(s) for s in FighterState)
_TRACKING_CODES = frozenset(int(t) for t in TrackingStatus)


def _f32(name: str, value: npt.ArrayLike, shape: tuple[int, ...]) -> FloatArray:
    """Little-endian float32 array of an exact shape and finite values, or ValueError."""
    arr = np.asarray(value, dtype=_F32)
    if arr.shape != shape:
        raise ValueError(f"{name}: shape {arr.shape}, expected {shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name}: non-finite value")
    return arr


def _set_f32(obj: object, name: str, shape: tuple[int, ...]) -> None:
    """Normalise a frozen dataclass array field (frozen forbids plain assignment)."""
    object.__setattr__(obj, name, _f32(name, getattr(obj, name), shape))


def _check_uint(name: str, value: int, bits: int) -> None:
    if not 0 <= value < (1 << bits):
        raise ValueError(f"{name}: {value} does not fit in uint{bits}")


@dataclass(frozen=True)
class FighterFrame:
    """One fighter's pose in a frame.

    root_position_m: (3,) float32, world metres. local_rotations: (J, 4) float32 quaternions
    x, y, z, w, each local to its parent joint (the root's is world), J >= 1.
    """

    fighter_id: int
    state: FighterState
    generation: int
    root_position_m: FloatArray
    local_rotations: FloatArray

    def __post_init__(self) -> None:
        _check_uint("fighter_id", self.fighter_id, 16)
        _check_uint("generation", self.generation, 16)
        object.__setattr__(self, "state", FighterState(self.state))
        _set_f32(self, "root_position_m", (3,))
        rot = np.asarray(self.local_rotations, dtype=_F32)
        if rot.ndim != 2 or rot.shape[1] != 4 or not 1 <= rot.shape[0] < (1 << 16):
            raise ValueError(f"local_rotations: shape {rot.shape}, expected (J, 4), 1 <= J < 65536")
        object.__setattr__(self, "local_rotations", _f32("local_rotations", rot, rot.shape))

    @property
    def joint_count(self) -> int:
        return int(self.local_rotations.shape[0])

    @property
    def nbytes(self) -> int:
        """Size of this fighter's block on the wire."""
        return FIGHTER_HEADER_BYTES + JOINT_BYTES * self.joint_count


def _identity() -> FloatArray:
    return np.array([0.0, 0.0, 0.0, 1.0], dtype=_F32)


def _zeros3() -> FloatArray:
    return np.zeros(3, dtype=_F32)


@dataclass(frozen=True)
class Frame:
    """One tick of the stream.

    head_position_m (3,), head_rotation (4,) x, y, z, w and target_position_m (3,): float32,
    world metres; meaningful only when the matching *_valid flag is set (the server then
    writes zeros and the identity). server_time_s: seconds since server start (monotonic).
    """

    frame_id: int
    server_time_s: float
    tracking: TrackingStatus = TrackingStatus.LOST
    head_valid: bool = False
    head_position_m: FloatArray = field(default_factory=_zeros3)
    head_rotation: FloatArray = field(default_factory=_identity)
    target_valid: bool = False
    target_position_m: FloatArray = field(default_factory=_zeros3)
    fighters: tuple[FighterFrame, ...] = ()

    def __post_init__(self) -> None:
        _check_uint("frame_id", self.frame_id, 32)
        if not (math.isfinite(self.server_time_s) and self.server_time_s >= 0.0):
            raise ValueError(f"server_time_s: {self.server_time_s} is not a finite time >= 0")
        object.__setattr__(self, "tracking", TrackingStatus(self.tracking))
        _set_f32(self, "head_position_m", (3,))
        _set_f32(self, "head_rotation", (4,))
        _set_f32(self, "target_position_m", (3,))
        object.__setattr__(self, "fighters", tuple(self.fighters))
        ids = [f.fighter_id for f in self.fighters]
        if len(set(ids)) != len(ids) or len(ids) >= (1 << 16):
            raise ValueError(f"fighters: duplicate ids or too many fighters: {ids}")

    @property
    def nbytes(self) -> int:
        """Size of the whole frame on the wire."""
        return HEADER_BYTES + sum(f.nbytes for f in self.fighters)


def encode_frame(frame: Frame) -> bytes:
    """The frame's exact wire bytes (see the module docstring for the layout)."""
    buf = bytearray(frame.nbytes)
    flags = (FLAG_HEAD_VALID if frame.head_valid else 0) | (
        FLAG_TARGET_VALID if frame.target_valid else 0
    )
    HEADER.pack_into(
        buf, 0, MAGIC, VERSION, len(frame.fighters), frame.frame_id, int(frame.tracking), flags, 0,
        frame.server_time_s, *frame.head_position_m.tolist(), *frame.head_rotation.tolist(),
        *frame.target_position_m.tolist(),
    )
    offset = HEADER_BYTES
    for f in frame.fighters:
        FIGHTER_HEADER.pack_into(
            buf, offset, f.fighter_id, int(f.state), 0, f.generation, f.joint_count,
            *f.root_position_m.tolist(),
        )
        # One vectorised copy of all J x 4 floats straight into the output buffer.
        view = np.frombuffer(buf, dtype=_F32, count=4 * f.joint_count, offset=offset + 20)
        view[:] = f.local_rotations.reshape(-1)
        offset += f.nbytes
    return bytes(buf)


def _check_header_start(data: memoryview) -> None:
    """Magic and version first, so garbage and future versions get the precise error."""
    n = len(data)
    if n >= 4 and bytes(data[:4]) != MAGIC:
        raise ParseError(f"bad magic {bytes(data[:4])!r}, expected {MAGIC!r}: not a Sparring frame")
    if n >= 6:
        (version,) = struct.unpack_from("<H", data, 4)
        if version != VERSION:
            raise UnsupportedVersionError(
                f"unsupported protocol version {version} (this codec speaks {VERSION})"
            )
    if n < HEADER_BYTES:
        raise ParseError(f"truncated: frame header needs {HEADER_BYTES} bytes, got {n}")


def _finite(name: str, arr: FloatArray) -> FloatArray:
    if not np.isfinite(arr).all():
        raise ParseError(f"{name}: non-finite float")
    return arr


def _decode_fighter(data: memoryview, offset: int, index: int) -> FighterFrame:
    where = f"fighter {index} at byte {offset}"
    if len(data) - offset < FIGHTER_HEADER_BYTES:
        raise ParseError(f"truncated: {where} needs {FIGHTER_HEADER_BYTES} header bytes, "
                         f"{len(data) - offset} left")
    fid, state, reserved, generation, joints = FIGHTER_HEADER.unpack_from(data, offset)[:5]
    if reserved != 0:
        raise ParseError(f"{where}: reserved byte is {reserved}, expected 0")
    if state not in _STATE_CODES:
        raise ParseError(f"{where}: unknown state code {state}")
    need = FIGHTER_HEADER_BYTES + JOINT_BYTES * joints
    if joints < 1 or len(data) - offset < need:
        raise ParseError(f"truncated or lying joint count: {where} announces {joints} joints, "
                         f"needs {need} bytes, {len(data) - offset} left")
    root = np.frombuffer(data, dtype=_F32, count=3, offset=offset + 8)
    rot = np.frombuffer(data, dtype=_F32, count=4 * joints, offset=offset + 20).reshape(joints, 4)
    return FighterFrame(fid, FighterState(state), generation, _finite(f"{where} root", root),
                        _finite(f"{where} rotations", rot))


def decode_frame(data: bytes | bytearray | memoryview) -> Frame:
    """Parse one wire frame. Arrays are read-only views into `data` when it is immutable bytes.

    Raises ParseError (UnsupportedVersionError for another protocol version) naming what is wrong;
    never IndexError or struct.error.
    """
    view = memoryview(data).cast("B")
    _check_header_start(view)
    (_, _, count, frame_id, tracking, flags, reserved, time_s) = HEADER.unpack_from(view, 0)[:8]
    if tracking not in _TRACKING_CODES:
        raise ParseError(f"unknown tracking status {tracking}")
    if flags & ~(FLAG_HEAD_VALID | FLAG_TARGET_VALID) or reserved != 0:
        raise ParseError(f"reserved header bits set (flags {flags:#04x}, reserved {reserved})")
    if not (math.isfinite(time_s) and time_s >= 0.0):
        raise ParseError(f"server time {time_s} is not a finite time >= 0")
    least = HEADER_BYTES + count * (FIGHTER_HEADER_BYTES + JOINT_BYTES)
    if least > len(view):
        raise ParseError(
            f"truncated or lying fighter count: {count} fighters need at least {least} bytes, "
            f"frame has {len(view)}"
        )
    fighters, offset = [], HEADER_BYTES
    for i in range(count):
        fighters.append(_decode_fighter(view, offset, i))
        offset += fighters[-1].nbytes
    if offset != len(view):
        raise ParseError(f"{len(view) - offset} trailing bytes after the last fighter")
    if len({f.fighter_id for f in fighters}) != count:
        raise ParseError(f"duplicate fighter ids {[f.fighter_id for f in fighters]}")
    head = np.frombuffer(view, dtype=_F32, count=7, offset=24)
    target = np.frombuffer(view, dtype=_F32, count=3, offset=52)
    return Frame(
        frame_id, time_s, TrackingStatus(tracking), bool(flags & FLAG_HEAD_VALID),
        _finite("head position", head[:3]), _finite("head rotation", head[3:]),
        bool(flags & FLAG_TARGET_VALID), _finite("target position", target), tuple(fighters),
    )
