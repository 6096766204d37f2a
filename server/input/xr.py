"""WebXR tracker messages (``/ws/tracker``) -> typed values (pure: a text in, values out).

A headset's page sends JSON text messages (``protocol/README.md``, "The headset tracker"):

    {"type": "auth", "token": "..."}
    {"type": "pose", "t_ms": 1734000000123.4,
     "bodies": [{"name": "head", "p": [x, y, z], "q": [qx, qy, qz, qw]}, ...]}

Poses are already in the room's world frame (the page applies its floor calibration):
metres, Y up, quaternions x, y, z, w. ``t_ms`` is the XR frame's time on the page's clock
(``performance.timeOrigin`` + the frame's timestamp, milliseconds). At most one entry per
body name, of ``BODIES``. Unknown fields are ignored (a newer page may add some).
Everything else raises ``ParseError``, whose ``reason`` is the short name it is counted
under in ``/api/health`` and whose message says what was wrong.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sparring.server.input.checks import position_problem, unit_quaternion
from sparring.server.input.samples import PoseSample
from sparring.server.output import strictjson

BODIES = ("head", "hand_left", "hand_right")
MAX_MESSAGE_CHARS = 2048  # three bodies with full float64 digits take about 700
SOURCE = "xr"


class ParseError(ValueError):
    """A tracker message that cannot be used: ``reason`` names the kind, the text the detail."""

    def __init__(self, reason: str, text: str) -> None:
        super().__init__(text)
        self.reason = reason


@dataclass(frozen=True)
class Auth:
    """The socket's credential (checked by the socket, not here: any value may be wrong)."""

    token: object


@dataclass(frozen=True)
class Body:
    """One tracked body: its name, position (m) and unit quaternion (x, y, z, w), world frame."""

    name: str
    pos_m: tuple[float, float, float]
    quat: tuple[float, float, float, float]


@dataclass(frozen=True)
class Poses:
    """One XR frame's bodies; ``t_ms``: the frame's time on the page's clock (ms)."""

    t_ms: float
    bodies: tuple[Body, ...]


def parse_message(text: str | None) -> Auth | Poses:
    """One received message (None: a binary one) -> Auth or Poses; ParseError if unusable."""
    if text is None:
        raise ParseError("binary-message", "expected a JSON text message")
    if len(text) > MAX_MESSAGE_CHARS:
        raise ParseError("oversize", f"message over {MAX_MESSAGE_CHARS} characters")
    msg = _json(text)
    kind = msg.get("type")
    if kind == "auth":
        return Auth(msg.get("token"))
    if kind != "pose":
        shown = kind[:40] if isinstance(kind, str) else kind
        raise ParseError("unknown-type", f"unknown message type {shown!r}; expected pose or auth")
    return Poses(_time_ms(msg.get("t_ms")), _bodies(msg.get("bodies")))


def _json(text: str) -> dict[str, Any]:
    try:
        msg = strictjson.loads(text)
    except strictjson.ParseError as exc:
        raise ParseError("non-finite", str(exc)) from None
    except (ValueError, RecursionError):
        raise ParseError("bad-json", "expected a JSON object with a type") from None
    if not isinstance(msg, dict):
        raise ParseError("bad-json", "expected a JSON object with a type")
    return msg


def _number(value: object) -> bool:
    return type(value) in (int, float)  # bool is not a number


def _time_ms(value: object) -> float:
    if not _number(value) or not 0.0 <= float(value) < 1e15:  # type: ignore[arg-type]
        raise ParseError("bad-time", "t_ms must be a number of milliseconds, 0 or more")
    return float(value)  # type: ignore[arg-type]


def _bodies(value: object) -> tuple[Body, ...]:
    if not isinstance(value, list) or not value:
        raise ParseError("bad-bodies", "bodies must be a non-empty list")
    if len(value) > len(BODIES):
        raise ParseError("too-many-bodies", f"at most {len(BODIES)} bodies, got {len(value)}")
    bodies = tuple(_body(i, b) for i, b in enumerate(value))
    if len({b.name for b in bodies}) != len(bodies):
        raise ParseError("duplicate-body", "each body may appear once per message")
    return bodies


def _body(i: int, value: object) -> Body:
    if not isinstance(value, dict):
        raise ParseError("bad-bodies", f"bodies[{i}] must be an object with name, p and q")
    name = value.get("name")
    if name not in BODIES:
        shown = name[:40] if isinstance(name, str) else name
        raise ParseError("unknown-body", f"bodies[{i}].name {shown!r}: expected {BODIES}")
    return Body(name, _position(i, value.get("p")), _quaternion(i, value.get("q")))


def _floats(value: object, count: int, what: str) -> list[float]:
    if not isinstance(value, list) or len(value) != count or not all(map(_number, value)):
        raise ParseError(f"bad-{what}", f"{what} must be a list of {count} numbers")
    return [float(v) for v in value]


def _position(i: int, value: object) -> tuple[float, float, float]:
    p = _floats(value, 3, "position")
    problem = position_problem(p)
    if problem is not None:
        raise ParseError("bad-position", f"bodies[{i}].p: {problem}")
    return p[0], p[1], p[2]


def _quaternion(i: int, value: object) -> tuple[float, float, float, float]:
    q = unit_quaternion(_floats(value, 4, "quaternion"))
    if q is None:
        raise ParseError("bad-quaternion", f"bodies[{i}].q is not a unit quaternion (x, y, z, w)")
    return q[0], q[1], q[2], q[3]


def samples(poses: Poses, t_s: float, names: Mapping[str, str]) -> list[PoseSample]:
    """The bodies as samples at server time ``t_s``, named by ``names`` (XR name -> body)."""
    time_s = poses.t_ms / 1000.0
    return [_sample(names.get(b.name, b.name), t_s, b, time_s) for b in poses.bodies]


def _sample(name: str, t_s: float, b: Body, tracker_time_s: float) -> PoseSample:
    return PoseSample(name, t_s, np.array(b.pos_m), np.array(b.quat), SOURCE, tracker_time_s)


def pose_json(t_ms: float, bodies: Sequence[Body]) -> str:
    """A pose message as a page sends it (for tests and Python senders)."""
    listed = [{"name": b.name, "p": list(b.pos_m), "q": list(b.quat)} for b in bodies]
    return json.dumps({"type": "pose", "t_ms": t_ms, "bodies": listed})
