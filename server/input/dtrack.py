"""ART DTrack's UDP ASCII output: parse a datagram into a frame, build one from values.

A DTrack controller sends one datagram per tracking frame (default UDP port 5000), lines
separated by CR LF, values in millimetres, rotation matrices stored column by column:

    fr <frame counter>
    ts <seconds since midnight, UTC, 6 decimals>
    ts2 <seconds since 1970> <microseconds>           (newer controllers; extras ignored)
    6dcal <number of calibrated bodies>
    6d <n> [id qu][x y z eta theta phi][b0 ... b8] ...  standard bodies, qu < 0: not tracked
    6di <n> [id st err][x y z][b0 ... b8] ...           hybrid bodies, st 0: not tracked
    3d <n> [id qu][x y z] ...                           single markers

Other lines (6df2, 6dmt, gl, 6dj, st, ...) are ignored, as DTrack's own SDK does, so newer
controllers keep working. Extra values inside a block are ignored (the angles of a 6d block
are; only the matrix is used). Everything else is strict: a missing `fr`, a repeated line,
garbage or unbalanced brackets, a count that differs from the blocks present or exceeds
MAX_COUNT, non-finite or absurd numbers, a tracked body whose matrix is not a rotation:
ParseError naming the line. Format checked against ART's DTrackSDK parser behaviour.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from sparring.server.input.checks import rotation_problem

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

DEFAULT_PORT = 5000
MAX_COUNT = 1000
MAX_DATAGRAM = 65536
MAX_ABS_MM = 1e7  # 10 km: a unit or parsing mistake, not a room
_BLOCKS_PER_ITEM = {"6d": 3, "6di": 3, "3d": 2}
_KEYWORDS = frozenset(("fr", "ts", "ts2", "6dcal", "6d", "6di", "3d"))


class ParseError(ValueError):
    """The datagram is not valid DTrack ASCII output; the message names the line."""


def _readonly(value: npt.ArrayLike, dtype: type, shape: tuple[int, ...]) -> np.ndarray:
    array: np.ndarray = np.array(value, dtype=dtype).reshape(shape)
    array.flags.writeable = False
    return array


@dataclass(frozen=True, eq=False)
class DTrackBody:
    """A standard (6d) body: id from 0, quality 0..1 (< 0: not tracked), pos_mm (3,) room mm,
    rot (3, 3) body -> room (columns are the body's axes)."""

    id: int
    quality: float
    pos_mm: FloatArray
    rot: FloatArray

    def __post_init__(self) -> None:
        object.__setattr__(self, "pos_mm", _readonly(self.pos_mm, np.float64, (3,)))
        object.__setattr__(self, "rot", _readonly(self.rot, np.float64, (3, 3)))

    @property
    def tracked(self) -> bool:
        return self.quality >= 0


@dataclass(frozen=True, eq=False)
class DTrackInertial:
    """A hybrid optical-inertial (6di) body: state 0 not tracked, 1 inertial, 2 optical,
    3 both; drift_deg the inertial drift estimate. pos_mm, rot as DTrackBody."""

    id: int
    state: int
    drift_deg: float
    pos_mm: FloatArray
    rot: FloatArray

    def __post_init__(self) -> None:
        object.__setattr__(self, "pos_mm", _readonly(self.pos_mm, np.float64, (3,)))
        object.__setattr__(self, "rot", _readonly(self.rot, np.float64, (3, 3)))

    @property
    def tracked(self) -> bool:
        return self.state > 0


@dataclass(frozen=True, eq=False)
class DTrackFrame:
    """One parsed datagram. ts_s: the `ts` line; ts2_s: the `ts2` line as seconds (or None).
    markers_*: the `3d` line, (N,) ids, (N,) quality, (N, 3) mm; has_markers: a `3d` line
    was present (even with zero markers)."""

    frame: int
    ts_s: float | None = None
    ts2_s: float | None = None
    calibrated: int | None = None
    bodies: tuple[DTrackBody, ...] = ()
    inertial: tuple[DTrackInertial, ...] = ()
    marker_ids: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))
    marker_quality: FloatArray = field(default_factory=lambda: np.zeros(0))
    marker_mm: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    has_markers: bool = False

    def __post_init__(self) -> None:
        ids = np.array(self.marker_ids, dtype=np.int64).reshape(-1)
        n = ids.shape[0]
        object.__setattr__(self, "marker_ids", _readonly(ids, np.int64, (n,)))
        object.__setattr__(self, "marker_quality", _readonly(self.marker_quality, np.float64, (n,)))
        object.__setattr__(self, "marker_mm", _readonly(self.marker_mm, np.float64, (n, 3)))
        object.__setattr__(self, "has_markers", self.has_markers or n > 0)

    @property
    def tracker_time_s(self) -> float | None:
        """The most precise tracker timestamp present (ts2, then ts), else None."""
        return self.ts2_s if self.ts2_s is not None else self.ts_s


# ---------------------------------------------------------------- parsing


class _Line:
    """Parsing state for one line, so every error names it."""

    def __init__(self, number: int, keyword: str, rest: str) -> None:
        self.line_no, self.keyword, self.rest = number, keyword, rest

    def error(self, what: str) -> ParseError:
        return ParseError(f"line {self.line_no} ({self.keyword!r}): {what}")

    def integer(self, token: str, what: str) -> int:
        if not token.isdigit() or len(token) > 12:
            raise self.error(f"{what} {token[:20]!r} is not a non-negative integer")
        return int(token)

    def number(self, token: str, what: str) -> float:
        try:
            value = float(token)
        except ValueError:
            raise self.error(f"{what} {token[:20]!r} is not a number") from None
        if "_" in token or not math.isfinite(value):
            raise self.error(f"{what} {token[:20]!r} is not a finite number")
        return value

    def numbers(self, tokens: list[str], count: int, what: str) -> list[float]:
        if len(tokens) < count:
            raise self.error(f"{what} block has {len(tokens)} values, needs {count}")
        try:
            values = list(map(float, tokens[:count]))
        except ValueError:
            raise self.error(f"{what} block has a value that is not a number") from None
        # float() also reads "1_000", "nan" and "inf"; any nan/inf makes the sum non-finite
        if not math.isfinite(math.fsum(values)) or any("_" in t for t in tokens[:count]):
            raise self.error(f"{what} block has a value that is not a finite number")
        return values

    def count_and_blocks(self) -> tuple[int, list[list[str]]]:
        head, bracket, tail = self.rest.partition("[")
        tokens = head.split()
        if len(tokens) != 1:
            raise self.error("expected a count before the blocks")
        count = self.integer(tokens[0], "count")
        if count > MAX_COUNT:
            raise self.error(f"count {count} exceeds {MAX_COUNT}")
        blocks = self._blocks(tail) if bracket else []
        expected = count * _BLOCKS_PER_ITEM[self.keyword]
        if len(blocks) != expected:
            raise self.error(f"count {count} needs {expected} blocks, found {len(blocks)}")
        return count, blocks

    def _blocks(self, text: str) -> list[list[str]]:
        """Blocks after the first '[': '<inner>] [<inner>] ...' with only spaces between."""
        blocks = []
        for part in text.split("["):
            inner, closed, after = part.partition("]")
            if not closed or "]" in after or after.strip():
                raise self.error("unbalanced brackets or garbage between blocks")
            blocks.append(inner.split())
        return blocks


def _position(line: _Line, tokens: list[str]) -> FloatArray:
    pos = line.numbers(tokens, 3, "position")
    if any(abs(v) > MAX_ABS_MM for v in pos):
        raise line.error(f"position {pos} beyond {MAX_ABS_MM:g} mm")
    return np.array(pos, dtype=np.float64)


def _rotation(line: _Line, tokens: list[str], tracked: bool) -> FloatArray:
    values = line.numbers(tokens, 9, "rotation")
    problem = rotation_problem(values) if tracked else None
    if problem is not None:
        raise line.error(f"rotation matrix of a tracked body: {problem}")
    return np.array(values, dtype=np.float64).reshape(3, 3).T  # stored column by column


def _parse_6d(line: _Line) -> tuple[DTrackBody, ...]:
    count, blocks = line.count_and_blocks()
    bodies = []
    for i in range(count):
        head, pos, rot = blocks[3 * i : 3 * i + 3]
        if len(head) < 2:
            raise line.error("body block needs [id quality]")
        body_id = line.integer(head[0], "body id")
        quality = line.number(head[1], "quality")
        rotation = _rotation(line, rot, tracked=quality >= 0)
        bodies.append(DTrackBody(body_id, quality, _position(line, pos), rotation))
    return tuple(bodies)


def _parse_6di(line: _Line) -> tuple[DTrackInertial, ...]:
    count, blocks = line.count_and_blocks()
    bodies = []
    for i in range(count):
        head, pos, rot = blocks[3 * i : 3 * i + 3]
        if len(head) < 3:
            raise line.error("hybrid body block needs [id state drift]")
        body_id = line.integer(head[0], "body id")
        state = line.integer(head[1], "state")
        if state > 3:
            raise line.error(f"state {state} is not 0..3")
        drift = line.number(head[2], "drift")
        rotation = _rotation(line, rot, tracked=state > 0)
        bodies.append(DTrackInertial(body_id, state, drift, _position(line, pos), rotation))
    return tuple(bodies)


def _parse_3d(line: _Line) -> tuple[list[int], list[float], list[FloatArray]]:
    count, blocks = line.count_and_blocks()
    ids, quality, pos = [], [], []
    for i in range(count):
        head, xyz = blocks[2 * i : 2 * i + 2]
        if len(head) < 2:
            raise line.error("marker block needs [id quality]")
        ids.append(line.integer(head[0], "marker id"))
        quality.append(line.number(head[1], "quality"))
        pos.append(_position(line, xyz))
    return ids, quality, pos


def _parse_scalar_line(line: _Line, fields: dict[str, object]) -> None:
    tokens = line.rest.split()
    if line.keyword == "ts2":
        if len(tokens) < 2:
            raise line.error("needs seconds and microseconds")
        usec = line.integer(tokens[1], "microseconds")
        if usec >= 1_000_000:
            raise line.error(f"microseconds {usec} out of range")
        fields["ts2_s"] = line.integer(tokens[0], "seconds") + usec * 1e-6
        return
    if len(tokens) != 1:
        raise line.error(f"expected one value, got {len(tokens)}")
    if line.keyword == "fr":
        fields["frame"] = line.integer(tokens[0], "frame counter")
    elif line.keyword == "ts":
        value = line.number(tokens[0], "timestamp")
        if value < 0:
            raise line.error("negative timestamp")
        fields["ts_s"] = value
    else:
        fields["calibrated"] = line.integer(tokens[0], "calibrated bodies")


def _lines(data: bytes) -> list[str]:
    if len(data) > MAX_DATAGRAM:
        raise ParseError(f"datagram of {len(data)} bytes exceeds {MAX_DATAGRAM}")
    try:
        text = data.rstrip(b"\0").decode("ascii")
    except UnicodeDecodeError as exc:
        raise ParseError(f"datagram is not ASCII (byte {exc.start})") from None
    if "\0" in text:
        raise ParseError("NUL byte inside the datagram")
    return text.splitlines()


def parse_datagram(data: bytes) -> DTrackFrame:
    """One DTrack UDP datagram -> DTrackFrame; ParseError (naming the line) if invalid."""
    fields: dict[str, object] = {}
    seen: set[str] = set()
    for number, text in enumerate(_lines(data), start=1):
        parts = text.split(None, 1)
        keyword = parts[0] if parts else ""
        if keyword not in _KEYWORDS:
            continue  # blank, or a line type we do not use (future DTrack versions too)
        line = _Line(number, keyword, parts[1] if len(parts) > 1 else "")
        if keyword in seen:
            raise line.error("line type repeated in one datagram")
        seen.add(keyword)
        if keyword == "6d":
            fields["bodies"] = _parse_6d(line)
        elif keyword == "6di":
            fields["inertial"] = _parse_6di(line)
        elif keyword == "3d":
            ids, quality, pos = _parse_3d(line)
            fields.update(marker_ids=ids, marker_quality=quality, has_markers=True)
            fields["marker_mm"] = np.array(pos, dtype=np.float64).reshape(-1, 3)
        else:
            _parse_scalar_line(line, fields)
    if "fr" not in seen:
        raise ParseError("no 'fr' (frame counter) line: truncated or not DTrack output")
    return DTrackFrame(**fields)  # type: ignore[arg-type]


# ---------------------------------------------------------------- building


def _fmt(values: Iterable[float]) -> str:
    # repr is the shortest text that reads back to the same float, so round trips are exact
    return " ".join(repr(float(v)) for v in values)


def _rot_text(rot: FloatArray) -> str:
    return _fmt(np.asarray(rot, dtype=np.float64).T.reshape(9))  # column by column


def format_frame(frame: DTrackFrame) -> bytes:
    """DTrackFrame -> one datagram, lines in a controller's order, CR LF separated.

    Positions are written as [x y z] (the angles are optional on the wire and unused here).
    """
    lines = [f"fr {frame.frame}"]
    if frame.ts_s is not None:
        lines.append(f"ts {frame.ts_s:.6f}")
    if frame.ts2_s is not None:
        seconds, usec = divmod(round(frame.ts2_s * 1e6), 1_000_000)
        lines.append(f"ts2 {seconds} {usec}")
    if frame.calibrated is not None:
        lines.append(f"6dcal {frame.calibrated}")
    if frame.bodies:
        blocks = [
            f"[{b.id} {b.quality!r}][{_fmt(b.pos_mm)}][{_rot_text(b.rot)}]" for b in frame.bodies
        ]
        lines.append(f"6d {len(frame.bodies)} " + " ".join(blocks))
    if frame.inertial:
        blocks = [
            f"[{b.id} {b.state} {b.drift_deg!r}][{_fmt(b.pos_mm)}][{_rot_text(b.rot)}]"
            for b in frame.inertial
        ]
        lines.append(f"6di {len(frame.inertial)} " + " ".join(blocks))
    if frame.has_markers:
        blocks = [
            f"[{i} {q!r}][{_fmt(p)}]"
            for i, q, p in zip(
                frame.marker_ids.tolist(),
                frame.marker_quality.tolist(),
                frame.marker_mm,
                strict=True,
            )
        ]
        lines.append(f"3d {len(blocks)} " + " ".join(blocks))
    return ("\r\n".join(lines) + "\r\n").encode("ascii")


def build_datagram(
    frame: int,
    *,
    bodies: Iterable[tuple[int, float, npt.ArrayLike, npt.ArrayLike]] = (),
    ts_s: float | None = None,
    ts2_s: float | None = None,
    calibrated: int | None = None,
    markers: Iterable[tuple[int, float, npt.ArrayLike]] | None = None,
) -> bytes:
    """A datagram from plain values: bodies as (id, quality, pos_mm (3,), rot (3, 3) body ->
    room), markers as (id, quality, pos_mm (3,)); None leaves the 3d line out. For tests and
    the tracker replay tool."""
    body_list = tuple(
        DTrackBody(i, q, np.asarray(p, dtype=np.float64), np.asarray(r, dtype=np.float64))
        for i, q, p, r in bodies
    )
    marker_list = list(markers) if markers is not None else []
    return format_frame(
        DTrackFrame(
            frame=frame,
            ts_s=ts_s,
            ts2_s=ts2_s,
            calibrated=calibrated,
            bodies=body_list,
            marker_ids=np.array([m[0] for m in marker_list], dtype=np.int64),
            marker_quality=np.array([m[1] for m in marker_list], dtype=np.float64),
            marker_mm=np.array([m[2] for m in marker_list], dtype=np.float64).reshape(-1, 3),
            has_markers=markers is not None,
        )
    )
