"""JSON text messages of protocol version 1: hello, skeleton, event (builders and parsers).

Parsers are strict about what version 1 defines (required fields, types, ranges) and tolerant
of additions (unknown fields are ignored, unknown event kinds parse as a bare Event), so the
server can add information without breaking clients. See README.md for the schemas.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

VERSION = 1
ORDERS = ("kick-left", "kick-right", "punch-left", "punch-right")
EVENT_KINDS = ("strike_started", "contact", "order_refused", "tracking_lost", "tracking_ok")


class ParseError(ValueError):
    """The text is not a valid version-1 message; the message says what is wrong."""


class UnsupportedVersionError(ParseError):
    """The hello announces a protocol version this client does not speak (must reject)."""


@dataclass(frozen=True)
class Skeleton:
    """A character's skeleton: J joints, parents precede children, joint 0 is the root.

    parents: (J,) int, -1 for the root. offsets_m: (J, 3) float64, metres, in the parent's
    frame (BVH OFFSET). strike_joints: strike name (e.g. "fist_left") -> joint name.
    """

    joint_names: tuple[str, ...]
    parents: npt.NDArray[np.int64]
    offsets_m: npt.NDArray[np.float64]
    strike_joints: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        names = tuple(self.joint_names)
        parents = np.asarray(self.parents, dtype=np.int64)
        offsets = np.asarray(self.offsets_m, dtype=np.float64)
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "parents", parents)
        object.__setattr__(self, "offsets_m", offsets)
        object.__setattr__(self, "strike_joints", dict(self.strike_joints))
        problem = _skeleton_problem(names, parents, offsets, self.strike_joints)
        if problem:
            raise ValueError(f"skeleton: {problem}")

    @property
    def joint_count(self) -> int:
        return len(self.joint_names)


def _skeleton_problem(
    names: tuple[str, ...], parents: np.ndarray, offsets: np.ndarray, strikes: Mapping[str, str]
) -> str | None:
    """Why this skeleton is invalid, or None."""
    J = len(names)
    if J < 1 or len(set(names)) != J or not all(isinstance(n, str) and n for n in names):
        return "joint names must be 1+ unique non-empty strings"
    if parents.shape != (J,) or parents[0] != -1:
        return f"parents must be {J} ints with parents[0] == -1"
    if not ((parents[1:] >= 0) & (parents[1:] < np.arange(1, J))).all():
        return "every non-root parent must be an earlier joint"
    if offsets.shape != (J, 3) or not np.isfinite(offsets).all():
        return f"offsets_m must be {J} x 3 finite numbers"
    unknown = sorted(str(v) for v in strikes.values() if v not in names)
    return f"strike joints name unknown joints {unknown}" if unknown else None


@dataclass(frozen=True)
class Fighter:
    """A fighter as announced: id (uint16, as in frames), character, generation, skeleton."""

    fighter_id: int
    character: str
    generation: int
    skeleton: Skeleton


@dataclass(frozen=True)
class Hello:
    """First message on every connection."""

    protocol: int
    rate_hz: float
    fighters: tuple[Fighter, ...]


@dataclass(frozen=True)
class SkeletonChange:
    """A fighter's character (so skeleton and generation) changed; frames follow with it."""

    fighter: Fighter


@dataclass(frozen=True)
class Event:
    """Something happened at server time t_s. Fields not used by a kind are None."""

    kind: str
    t_s: float
    fighter_id: int | None = None
    order: str | None = None
    target_m: tuple[float, float, float] | None = None
    point_m: tuple[float, float, float] | None = None
    error_m: float | None = None
    reason: str | None = None
    # Further fields of the kind (order_id, clip, search_ms, head_error_m, hit, ...): JSON values.
    extra: Mapping[str, Any] = field(default_factory=dict)


Message = Hello | SkeletonChange | Event

# Which Event fields each known kind requires (JSON key -> attribute).
_REQUIRED: dict[str, tuple[str, ...]] = {
    "strike_started": ("fighter", "order", "target_m"),
    "contact": ("fighter", "order", "point_m", "error_m"),
    "order_refused": ("order", "reason"),
    "tracking_lost": (),
    "tracking_ok": (),
}


def _fighter_json(f: Fighter) -> dict[str, Any]:
    s = f.skeleton
    return {
        "id": f.fighter_id, "character": f.character, "generation": f.generation,
        "skeleton": {
            "joints": list(s.joint_names), "parents": s.parents.tolist(),
            "offsets_m": s.offsets_m.tolist(), "strike_joints": dict(s.strike_joints),
        },
    }


def hello_json(rate_hz: float, fighters: tuple[Fighter, ...] | list[Fighter]) -> str:
    """The hello text message for this server."""
    body = {"type": "hello", "protocol": VERSION, "rate_hz": rate_hz,
            "fighters": [_fighter_json(f) for f in fighters]}
    return json.dumps(body)


def skeleton_json(fighter: Fighter) -> str:
    """The skeleton text message sent when a fighter's character changes."""
    return json.dumps({"type": "skeleton", "fighter": _fighter_json(fighter)})


def event_json(event: Event) -> str:
    """The event text message; None fields are left out."""
    body: dict[str, Any] = {"type": "event", "kind": event.kind, "t_s": event.t_s}
    extras = {"fighter": event.fighter_id, "order": event.order, "target_m": event.target_m,
              "point_m": event.point_m, "error_m": event.error_m, "reason": event.reason}
    body.update({k: (list(v) if isinstance(v, tuple) else v)
                 for k, v in extras.items() if v is not None})
    body.update({k: v for k, v in event.extra.items() if k not in body})
    return json.dumps(body)


def encode_message(message: Message) -> str:
    """Any JSON message to its text."""
    if isinstance(message, Hello):
        return hello_json(message.rate_hz, message.fighters)
    if isinstance(message, SkeletonChange):
        return skeleton_json(message.fighter)
    return event_json(message)


# ---- parsing: every check names the JSON path that is wrong ----


def _get(obj: Mapping[str, Any], key: str, path: str) -> Any:
    if key not in obj:
        raise ParseError(f"{path}: missing field {key!r}")
    return obj[key]


def _int(value: Any, path: str, lo: int, hi: int) -> int:
    # bool is an int subclass in Python, never a valid count or id on the wire.
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ParseError(f"{path}: expected an integer in [{lo}, {hi}], got {value!r}")
    return value


def _num(value: Any, path: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ParseError(f"{path}: expected a finite number, got {value!r}")
    return float(value)


def _str(value: Any, path: str) -> str:
    if not isinstance(value, str):
        raise ParseError(f"{path}: expected a string, got {value!r}")
    return value


def _obj(value: Any, path: str) -> Mapping[str, Any]:
    if not isinstance(value, dict):
        raise ParseError(f"{path}: expected an object, got {type(value).__name__}")
    return value


def _list(value: Any, path: str) -> list[Any]:
    if not isinstance(value, list):
        raise ParseError(f"{path}: expected an array, got {type(value).__name__}")
    return value


def _vec3(value: Any, path: str) -> tuple[float, float, float]:
    items = _list(value, path)
    if len(items) != 3:
        raise ParseError(f"{path}: expected 3 numbers, got {len(items)}")
    x, y, z = (_num(v, f"{path}[{i}]") for i, v in enumerate(items))
    return (x, y, z)


def _parse_skeleton(raw: Any, path: str) -> Skeleton:
    obj = _obj(raw, path)
    names = [_str(n, f"{path}.joints[{i}]") for i, n in enumerate(_list(_get(obj, "joints", path),
                                                                        f"{path}.joints"))]
    J = len(names)
    parents = [_int(p, f"{path}.parents[{i}]", -1, max(J - 1, 0))
               for i, p in enumerate(_list(_get(obj, "parents", path), f"{path}.parents"))]
    offsets = [_vec3(o, f"{path}.offsets_m[{i}]")
               for i, o in enumerate(_list(_get(obj, "offsets_m", path), f"{path}.offsets_m"))]
    strikes = _obj(obj.get("strike_joints", {}), f"{path}.strike_joints")
    strike_map = {k: _str(v, f"{path}.strike_joints.{k}") for k, v in strikes.items()}
    try:
        return Skeleton(tuple(names), np.array(parents, dtype=np.int64).reshape(-1),
                        np.array(offsets, dtype=np.float64).reshape(-1, 3), strike_map)
    except ValueError as exc:
        raise ParseError(f"{path}: {exc}") from None


def _parse_fighter(raw: Any, path: str) -> Fighter:
    obj = _obj(raw, path)
    return Fighter(
        fighter_id=_int(_get(obj, "id", path), f"{path}.id", 0, 0xFFFF),
        character=_str(_get(obj, "character", path), f"{path}.character"),
        generation=_int(_get(obj, "generation", path), f"{path}.generation", 0, 0xFFFF),
        skeleton=_parse_skeleton(_get(obj, "skeleton", path), f"{path}.skeleton"),
    )


def _parse_hello(obj: Mapping[str, Any]) -> Hello:
    version = _get(obj, "protocol", "hello")
    if version != VERSION or isinstance(version, bool):
        raise UnsupportedVersionError(
            f"unsupported protocol version {version!r} (this client speaks {VERSION})"
        )
    rate_hz = _num(_get(obj, "rate_hz", "hello"), "hello.rate_hz")
    if rate_hz <= 0:
        raise ParseError(f"hello.rate_hz: must be > 0, got {rate_hz}")
    raw = _list(_get(obj, "fighters", "hello"), "hello.fighters")
    fighters = tuple(_parse_fighter(f, f"hello.fighters[{i}]") for i, f in enumerate(raw))
    ids = [f.fighter_id for f in fighters]
    if len(set(ids)) != len(ids):
        raise ParseError(f"hello.fighters: duplicate ids {ids}")
    return Hello(VERSION, rate_hz, fighters)


_EVENT_KEYS = frozenset(
    ("type", "kind", "t_s", "fighter", "order", "target_m", "point_m", "error_m", "reason")
)


def _parse_event(obj: Mapping[str, Any]) -> Event:
    kind = _str(_get(obj, "kind", "event"), "event.kind")
    for key in _REQUIRED.get(kind, ()):
        _get(obj, key, f"event {kind}")
    fighter, order, reason = obj.get("fighter"), obj.get("order"), obj.get("reason")
    if kind in ("strike_started", "contact") and order not in ORDERS:
        raise ParseError(f"event.order: expected one of {ORDERS}, got {order!r}")
    error_m = None if obj.get("error_m") is None else _num(obj["error_m"], "event.error_m")
    if error_m is not None and error_m < 0:
        raise ParseError(f"event.error_m: a distance must be >= 0, got {error_m}")
    return Event(
        kind=kind,
        t_s=_num(_get(obj, "t_s", "event"), "event.t_s"),
        fighter_id=None if fighter is None else _int(fighter, "event.fighter", 0, 0xFFFF),
        order=None if order is None else _str(order, "event.order"),
        target_m=None if obj.get("target_m") is None else _vec3(obj["target_m"], "event.target_m"),
        point_m=None if obj.get("point_m") is None else _vec3(obj["point_m"], "event.point_m"),
        error_m=error_m,
        reason=None if reason is None else _str(reason, "event.reason"),
        extra={k: v for k, v in obj.items() if k not in _EVENT_KEYS},
    )


def parse_message(text: str | bytes) -> Message:
    """Parse one JSON text message. Raises ParseError (UnsupportedVersionError for a hello of
    another protocol version) naming what is wrong."""
    try:
        raw = json.loads(text)
    except (ValueError, RecursionError) as exc:  # JSONDecodeError and bad UTF-8 are ValueErrors
        raise ParseError(f"not JSON: {exc}") from None
    obj = _obj(raw, "message")
    kind = obj.get("type")
    if kind == "hello":
        return _parse_hello(obj)
    if kind == "skeleton":
        return SkeletonChange(_parse_fighter(_get(obj, "fighter", "skeleton"), "skeleton.fighter"))
    if kind == "event":
        return _parse_event(obj)
    raise ParseError(f"message: unknown type {kind!r}")
