"""Keyframe files: one JSON document per clip, parsed into flat keyed channels.

A file (``server/library/keyframes/<clip>.json``) holds the clip's annotation fields
(``type``, ``side``, ``level``, ``strike_joint``, ``contact_s``...), ``duration_s``,
``keys`` and ``contacts``; or, for a generated clip, just ``mirror_of``.

Each key is ``{"t_s": ..., <channels>}``; a channel left out keeps the previous key's
value, and ``"pose": "guard"`` first resets every channel to the guard's first key
(the first key of every clip starts from the guard). Channels:

- ``root_m``: ``[x, y, z]`` the Hips joint, metres, in the fighter's frame at the
  clip's start (+Z forward, +X the fighter's left, Y up).
- ``yaw_deg``: the pelvis heading about +Y (positive turns the hips to the left).
- ``rot_deg``: ``{joint: [x, y, z]}`` Euler degrees relative to the rest T-pose,
  composed as R = Rz Rx Ry (the BVH channel order ZXY); the Hips entry tilts the
  pelvis after the yaw. Leg joints here only act while that foot is in the air.
- ``fists_m``: ``{"LeftFist"|"RightFist": [x, y, z]}`` the fist relative to the Hips
  joint (fighter's axes, metres); the arm is solved by two-bone IK.
- ``elbows``: ``{"LeftFist"|"RightFist": [x, y, z]}`` the direction the elbow points.
- ``ankles_m`` / ``knees``: ``{"Left"|"Right": [x, y, z]}`` an airborne leg's ankle
  relative to the Hips joint and its knee direction (two-bone IK, as the arms);
  the foot then keeps its keyed ``rot_deg``. Overridden while the foot is planted.

A channel first keyed at a later key holds that first value before it.

A contact ``{"foot": "Left"|"Right", "from_s", "to_s", "toe_m": [x, z], "yaw_deg"}``
plants that foot flat with its ball (the ToeBase joint) at ``toe_m``; ``toe_m`` and
``yaw_deg`` default to the guard's stance.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import quat

Array = NDArray[np.float64]
Pose = dict[str, Array]
FISTS = ("LeftFist", "RightFist")
FEET = ("Left", "Right")


class ParseError(ValueError):
    """A keyframe file that cannot be used: names the file and what is wrong."""


@dataclass(frozen=True, eq=False)
class Contact:
    """A foot flat from ``from_s`` to ``to_s``: ball at ``toe_xz_m``, heading ``yaw_rad``."""

    foot: str
    from_s: float
    to_s: float
    toe_xz_m: tuple[float, float]
    yaw_rad: float


@dataclass(frozen=True, eq=False)
class KeyClip:
    """A parsed keyframe file: ``times_s`` ``(K,)`` and one ``(K, n)`` array per channel."""

    name: str
    meta: dict[str, Any]
    duration_s: float
    times_s: Array = field(default_factory=lambda: np.zeros(0))
    channels: dict[str, Array] = field(default_factory=dict)
    contacts: tuple[Contact, ...] = ()
    mirror_of: str | None = None


def euler_to_rotvec(xyz_deg: Any) -> Array:
    """Rotation vector ``(3,)`` (radians) of Euler ``[x, y, z]`` degrees composed Rz Rx Ry."""
    x, y, z = np.deg2rad(np.asarray(xyz_deg, dtype=np.float64))
    q = quat.from_euler("ZXY", [z, x, y])
    return quat_to_rotvec(q)


def quat_to_rotvec(q: Array) -> Array:
    """Rotation vectors ``(..., 3)`` of quaternions ``(..., 4)`` (the short way)."""
    q = np.where(q[..., 3:4] < 0.0, -q, q)
    ang = quat.angle(q)[..., None]
    s = np.linalg.norm(q[..., :3], axis=-1, keepdims=True)
    return np.where(s > 1e-12, q[..., :3] / np.maximum(s, 1e-300) * ang, 2.0 * q[..., :3])


def rotvec_to_quat(r: Array) -> Array:
    """Quaternions ``(..., 4)`` of rotation vectors ``(..., 3)`` (radians)."""
    ang = np.linalg.norm(r, axis=-1)
    axis = r / np.maximum(ang, 1e-300)[..., None]
    return quat.from_axis_angle(np.where((ang > 0)[..., None], axis, [1.0, 0.0, 0.0]), ang)


def _vec(v: Any, n: int, what: str) -> Array:
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{what} must be {n} finite numbers, got {v!r}")
    return a


def key_channels(key: dict[str, Any], joints: tuple[str, ...]) -> Pose:
    """The channels one key sets (without inheritance)."""
    out: Pose = {}
    if "root_m" in key:
        out["root"] = _vec(key["root_m"], 3, "root_m")
    if "yaw_deg" in key:
        out["yaw"] = np.deg2rad(_vec(key["yaw_deg"], 1, "yaw_deg"))
    for joint, xyz in key.get("rot_deg", {}).items():
        if joint not in joints:
            raise ValueError(f"rot_deg names an unknown joint {joint!r}")
        out["rot:" + joint] = euler_to_rotvec(_vec(xyz, 3, f"rot_deg.{joint}"))
    for kind, name in (("fists_m", "fist:"), ("elbows", "elbow:")):
        for fist, xyz in key.get(kind, {}).items():
            if fist not in FISTS:
                raise ValueError(f"{kind} names {fist!r}, expected one of {FISTS}")
            out[name + fist] = _vec(xyz, 3, f"{kind}.{fist}")
    for kind, name in (("ankles_m", "ankle:"), ("knees", "knee:")):
        for foot, xyz in key.get(kind, {}).items():
            if foot not in FEET:
                raise ValueError(f"{kind} names {foot!r}, expected one of {FEET}")
            out[name + foot] = _vec(xyz, 3, f"{kind}.{foot}")
    return out


def _contact(doc: dict[str, Any], stance: dict[str, tuple[tuple[float, float], float]]) -> Contact:
    foot = str(doc["foot"])
    if foot not in FEET:
        raise ValueError(f"contact foot must be one of {FEET}, got {foot!r}")
    toe, yaw = stance.get(foot, ((0.0, 0.0), 0.0))
    if "toe_m" in doc:
        x, z = _vec(doc["toe_m"], 2, "toe_m")
        toe = (float(x), float(z))
    if "yaw_deg" in doc:
        yaw = float(np.deg2rad(doc["yaw_deg"]))
    return Contact(foot, float(doc["from_s"]), float(doc["to_s"]), toe, yaw)


def guard_pose(guard: KeyClip) -> Pose:
    """The guard's first key: every channel of the fighting stance."""
    return {name: values[0] for name, values in guard.channels.items()}


def guard_stance(guard: KeyClip) -> dict[str, tuple[tuple[float, float], float]]:
    """Each foot's planted ball position ``(x, z)`` and heading in the guard."""
    return {c.foot: (c.toe_xz_m, c.yaw_rad) for c in reversed(guard.contacts)}


def _keys(doc: dict[str, Any], joints: tuple[str, ...], base: Pose) -> tuple[Array, Pose]:
    pose, times, rows = dict(base), [], []
    for key in doc["keys"]:
        if key.get("pose") == "guard":
            pose = dict(base)
        pose.update(key_channels(key, joints))
        if not base:  # the guard file: its own first key is the guard pose
            base = dict(pose)
        times.append(float(key["t_s"]))
        rows.append(dict(pose))
    names = sorted(set().union(*rows))
    for n in names:  # a channel first keyed later holds its first value before that
        first = next(r[n] for r in rows if n in r)
        for r in rows:
            r.setdefault(n, first)
    return np.array(times), {n: np.stack([r[n] for r in rows]) for n in names}


def parse(doc: dict[str, Any], joints: tuple[str, ...], guard: KeyClip | None) -> KeyClip:
    """A :class:`KeyClip` from a keyframe document (``guard`` is None for the guard itself)."""
    name = str(doc["name"])
    meta = {k: v for k, v in doc.items() if k not in ("name", "keys", "contacts", "mirror_of")}
    if "mirror_of" in doc:
        return KeyClip(name, meta, 0.0, mirror_of=str(doc["mirror_of"]))
    base = guard_pose(guard) if guard is not None else {}
    stance = guard_stance(guard) if guard is not None else {}
    times, channels = _keys(doc, joints, base)
    if np.any(np.diff(times) <= 0.0) or times[0] != 0.0:
        raise ValueError("key times must start at 0 and increase strictly")
    duration = float(doc.get("duration_s", times[-1]))
    contacts = tuple(_contact(c, stance) for c in doc.get("contacts", []))
    return KeyClip(name, meta, duration, times, channels, contacts)


def load(path: str | Path, joints: tuple[str, ...], guard: KeyClip | None) -> KeyClip:
    """Read one keyframe file (``ParseError`` naming it if it is unusable)."""
    path = Path(path)
    try:
        return parse(json.loads(path.read_text(encoding="utf-8")), joints, guard)
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise ParseError(f"{path}: {type(exc).__name__}: {exc}") from None
