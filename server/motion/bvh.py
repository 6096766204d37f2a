"""BVH read and write for any hierarchy.

Why our own reader rather than pybvh or bvhio: both build a Python object per joint
and per frame, hold angles as Python floats, and fail deep inside their own code on
a malformed file. This one parses the MOTION block in one numpy conversion, turns
each group of joints sharing a rotation order into quaternions in one scipy call,
converts units and the up axis once, here, and reports every problem as one
``BvhError`` naming the file and the line.

Conventions:
- Position channels replace a joint's OFFSET (the root's are its absolute position;
  adding the OFFSET too would lift the body of files such as ACCAD's that store
  the first frame's position there).
- Rotation channels are intrinsic Euler angles in file order (``Zrotation Xrotation
  Yrotation`` is R = Rz Rx Ry), in degrees in the file, quaternions x,y,z,w inside.
- ``scale`` multiplies file lengths into metres (0.01 for centimetres).
- ``up="z"`` turns a Z-up file into the program's Y-up world (x, y, z) -> (x, z, -y).

Limits (stated so a crafted file costs nothing): at most ``MAX_JOINTS`` joints and
``MAX_FRAMES`` frames.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import quat
from sparring.server.motion.motion import Motion
from sparring.server.motion.skeleton import POSITION_CHANNELS, ROTATION_CHANNELS, Skeleton

MAX_JOINTS = 1024
MAX_FRAMES = 1_000_000
_CHANNELS = POSITION_CHANNELS + ROTATION_CHANNELS
_Z_UP_TO_Y_UP = quat.from_axis_angle(np.array([1.0, 0.0, 0.0]), -np.pi / 2)


class BvhError(ValueError):
    """A malformed BVH file: names the file and the line."""

    def __init__(self, source: str, line: int, message: str) -> None:
        super().__init__(f"{source}:{line}: {message}")
        self.source, self.line, self.reason = source, line, message


ParseError = BvhError


class _Tokens:
    """Whitespace tokens of the HIERARCHY block with their line numbers."""

    def __init__(self, lines: list[str], source: str) -> None:
        self.items = [(t, i + 1) for i, ln in enumerate(lines) for t in ln.split()]
        self.pos, self.source = 0, source
        self.last_line = len(lines)

    def next(self, what: str) -> tuple[str, int]:
        if self.pos >= len(self.items):
            raise BvhError(self.source, self.last_line, f"file ends where {what} was expected")
        tok = self.items[self.pos]
        self.pos += 1
        return tok

    def expect(self, word: str) -> int:
        tok, line = self.next(repr(word))
        if tok != word:
            raise BvhError(self.source, line, f"expected {word!r}, found {tok!r}")
        return line

    def number(self, what: str) -> float:
        tok, line = self.next(what)
        try:
            value = float(tok)
        except ValueError:
            raise BvhError(self.source, line, f"{what} must be a number, found {tok!r}") from None
        if not np.isfinite(value):
            raise BvhError(self.source, line, f"{what} is not finite ({tok})")
        return value


class _Hierarchy:
    def __init__(self) -> None:
        self.names: list[str] = []
        self.parents: list[int] = []
        self.offsets: list[list[float]] = []
        self.channels: list[tuple[str, ...]] = []
        self.end_parents: list[int] = []
        self.end_offsets: list[list[float]] = []


def _parse_offset(tok: _Tokens) -> list[float]:
    tok.expect("OFFSET")
    return [tok.number("OFFSET value") for _ in range(3)]


def _parse_channels(tok: _Tokens) -> tuple[str, ...]:
    line = tok.expect("CHANNELS")
    count = tok.number("channel count")
    if count != int(count) or not 0 <= count <= 6:
        raise BvhError(tok.source, line, f"channel count must be 0 to 6, found {count:g}")
    found = [tok.next("a channel name") for _ in range(int(count))]
    for name, ln in found:
        if name not in _CHANNELS:
            raise BvhError(tok.source, ln, f"unknown channel {name!r}")
    names = tuple(name for name, _ in found)
    if len(set(names)) != len(names):
        raise BvhError(tok.source, line, f"repeated channel in {' '.join(names)}")
    return names


def _open_joint(tok: _Tokens, h: _Hierarchy, parent: int) -> int:
    """Read a joint's name, OFFSET and CHANNELS; returns its index."""
    name, line = tok.next("a joint name")
    if name in h.names:
        raise BvhError(tok.source, line, f"joint name {name!r} used twice")
    if len(h.names) >= MAX_JOINTS:
        raise BvhError(tok.source, line, f"more than {MAX_JOINTS} joints")
    h.names.append(name)
    h.parents.append(parent)
    tok.expect("{")
    h.offsets.append(_parse_offset(tok))
    h.channels.append(_parse_channels(tok))
    return len(h.names) - 1


def _parse_joints(tok: _Tokens, h: _Hierarchy) -> None:
    """The ROOT joint and everything under it, with an explicit stack: a chain as deep as
    ``MAX_JOINTS`` must not reach Python's recursion limit."""
    open_joints = [_open_joint(tok, h, -1)]
    while open_joints:
        word, line = tok.next("JOINT, End Site or '}'")
        if word == "}":
            open_joints.pop()
        elif word == "JOINT":
            open_joints.append(_open_joint(tok, h, open_joints[-1]))
        elif word == "End":
            tok.expect("Site")
            tok.expect("{")
            h.end_parents.append(open_joints[-1])
            h.end_offsets.append(_parse_offset(tok))
            tok.expect("}")
        else:
            raise BvhError(tok.source, line, f"expected JOINT, End Site or '}}', found {word!r}")


def _parse_hierarchy(lines: list[str], source: str) -> Skeleton:
    tok = _Tokens(lines, source)
    tok.expect("HIERARCHY")
    tok.expect("ROOT")
    h = _Hierarchy()
    _parse_joints(tok, h)
    if tok.pos < len(tok.items):
        word, line = tok.items[tok.pos]
        raise BvhError(source, line, f"unexpected {word!r} after the root joint (a second ROOT?)")
    return Skeleton(
        tuple(h.names),
        np.array(h.parents),
        np.array(h.offsets),
        tuple(h.channels),
        np.array(h.end_parents, dtype=np.int64),
        np.array(h.end_offsets).reshape(-1, 3),
    )


def _header_value(lines: list[str], at: int, key: str, source: str) -> str:
    if at >= len(lines):
        raise BvhError(source, at, f"file ends where '{key}' was expected")
    m = re.fullmatch(rf"\s*{key}\s*(\S+)\s*", lines[at])
    if not m:
        raise BvhError(source, at + 1, f"expected '{key} <value>', found {lines[at].strip()!r}")
    return m.group(1)


def _parse_frames_header(lines: list[str], start: int, source: str) -> tuple[int, float]:
    frames_txt = _header_value(lines, start, "Frames:", source)
    try:
        n_frames = int(frames_txt)
    except ValueError:
        raise BvhError(
            source, start + 1, f"frame count must be an integer, found {frames_txt!r}"
        ) from None
    if not 0 < n_frames <= MAX_FRAMES:
        raise BvhError(source, start + 1, f"frame count {n_frames} outside 1..{MAX_FRAMES}")
    time_txt = _header_value(lines, start + 1, "Frame Time:", source)
    try:
        frame_time = float(time_txt)
    except ValueError:
        raise BvhError(
            source, start + 2, f"frame time must be a number, found {time_txt!r}"
        ) from None
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise BvhError(source, start + 2, f"frame time must be positive, found {time_txt}")
    return n_frames, frame_time


def _parse_values(
    lines: list[str], first: int, n_frames: int, n_channels: int, source: str
) -> NDArray[np.float64]:
    rows = [(i + 1, ln) for i, ln in enumerate(lines[first:], start=first) if ln.strip()]
    if len(rows) < n_frames:
        raise BvhError(
            source,
            len(lines),
            f"truncated MOTION block: {n_frames} frames declared, {len(rows)} found",
        )
    if len(rows) > n_frames:
        raise BvhError(source, rows[n_frames][0], f"more frame lines than the {n_frames} declared")
    split = [ln.split() for _, ln in rows]
    for (line, _), values in zip(rows, split, strict=True):
        if len(values) != n_channels:
            raise BvhError(
                source, line, f"{len(values)} values on a frame line, expected {n_channels}"
            )
    try:
        data = np.array([v for vals in split for v in vals], dtype=np.float64)
    except ValueError:
        data = _locate_bad_number(rows, split, source)
    data = data.reshape(n_frames, n_channels)
    bad = ~np.isfinite(data)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise BvhError(source, rows[row][0], f"value {col + 1} is not finite ({split[row][col]})")
    return data


def _locate_bad_number(
    rows: list[tuple[int, str]], split: list[list[str]], source: str
) -> NDArray[np.float64]:
    for (line, _), values in zip(rows, split, strict=True):
        for v in values:
            try:
                float(v)
            except ValueError:
                raise BvhError(source, line, f"not a number: {v!r}") from None
    raise AssertionError("unreachable: numpy rejected values that float() accepts")


def _motion_from_values(skel: Skeleton, data: NDArray[np.float64], frame_time: float) -> Motion:
    n_frames = data.shape[0]
    lpos = np.broadcast_to(skel.offsets_m, (n_frames, skel.n_joints, 3)).copy()
    lrot = quat.identity((n_frames, skel.n_joints))
    by_order: dict[str, tuple[list[int], list[list[int]]]] = {}
    col = 0
    for j, chans in enumerate(skel.channels):
        rot_cols = []
        for c in chans:
            if c in POSITION_CHANNELS:
                lpos[:, j, POSITION_CHANNELS.index(c)] = data[:, col]
            else:
                rot_cols.append(col)
            col += 1
        if rot_cols:
            joints, cols = by_order.setdefault(skel.rotation_order(j), ([], []))
            joints.append(j)
            cols.append(rot_cols)
    for order, (joints, cols) in by_order.items():
        angles = np.deg2rad(data[:, np.array(cols)])
        lrot[:, joints] = quat.from_euler(order, angles.reshape(-1, len(order))).reshape(
            n_frames, len(joints), 4
        )
    return Motion(skel, lrot, lpos, frame_time)


def _convert(motion: Motion, scale: float, up: str) -> Motion:
    skel = motion.skeleton.scaled(scale)
    lpos = motion.lpos_m * scale
    lrot = motion.lrot
    if up == "z":
        lrot = lrot.copy()
        lrot[:, 0] = quat.mul(_Z_UP_TO_Y_UP, lrot[:, 0])
        lpos[:, 0] = quat.apply(_Z_UP_TO_Y_UP, lpos[:, 0])
        offsets = skel.offsets_m.copy()
        offsets[0] = quat.apply(_Z_UP_TO_Y_UP, offsets[0])
        skel = skel.with_offsets(offsets)
    elif up != "y":
        raise ValueError(f"up must be 'y' or 'z', got {up!r}")
    return Motion(skel, lrot, lpos, motion.frame_time_s)


def parse(text: str, *, source: str = "<string>", scale: float = 1.0, up: str = "y") -> Motion:
    """A motion from BVH text (see the module docstring for units and conventions)."""
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    motion_at = next((i for i, ln in enumerate(lines) if ln.strip() == "MOTION"), None)
    if motion_at is None:
        raise BvhError(source, len(lines), "no MOTION section")
    skel = _parse_hierarchy(lines[:motion_at], source)
    n_frames, frame_time = _parse_frames_header(lines, motion_at + 1, source)
    data = _parse_values(lines, motion_at + 3, n_frames, skel.n_channels, source)
    return _convert(_motion_from_values(skel, data, frame_time), scale, up)


def read(path: str | Path, *, scale: float = 1.0, up: str = "y") -> Motion:
    """Read a BVH file; ``scale`` turns its units into metres (0.01 for cm)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="strict")
    except UnicodeDecodeError as exc:
        raise BvhError(str(path), 1, f"not a text file ({exc.reason})") from None
    return parse(text, source=str(path), scale=scale, up=up)
