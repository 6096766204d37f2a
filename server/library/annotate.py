"""Automatic annotation of unannotated clips from the motion itself.

The paper's database keys each clip by its semantics (kick or punch), the striking
segment and the contact instant. This finds them from joint positions, so a folder
of unknown BVH files can be indexed:

- Every strike point (both fists, both toe tips) is followed in the fighter's own
  frame: relative to the chest (fists) or the hips (feet), turned by the pelvis
  heading (from the hip joints, so any rest pose works; ACCAD takes are not aligned
  and its stance is bladed about 50 degrees). Its **departure** is the distance from its
  median place in that frame: the guard for a fist, the standing spot for a foot.
  A fist that goes up (uppercut, block) departs as much as one that goes out; going
  down does not count, so the dip before an uppercut is not taken for the strike.
- type, in this order: **kick** if a foot departs more than ``KICK_DEPARTURE`` and
  rises above ``KICK_HEIGHT`` (a turning walk swings a foot far in the body frame);
  **defence** (block, slip or duck, its zone, arm and cover frame: ``defences``, whose
  docstring has the rules) unless the fastest fist strikes; **punch** if a fist departs
  fast and far and either dominates the other hand or leaves a raised guard (a walker's
  arm swing does neither); **step** if the hips travel; **guard** if the fists stay up;
  else **other**.
- the striking side is the limb with the highest peak speed x departure.
- contact: the first departure peak after the limb's peak outward speed, i.e. its
  farthest extension. Every other peak at least half as prominent is a strike too.
- level: contact height over the actor's height (``LEVELS``).

A clip with a side (a right kick, a left step, a left block) can be mirrored
(``sparring.server.motion.mirror``); ``mirrored`` gives its copy's annotation: the same
frames, heights and level, sides and joints exchanged.

All lengths are in units of the actor's height while deciding, so the thresholds fit
any actor size; results are in metres and frames.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sparring.server.library import defences
from sparring.server.motion import joint_map, kinematics, quat, units
from sparring.server.motion.joint_map import SIDES, JointMap
from sparring.server.motion.mirror import swap_side_name
from sparring.server.motion.motion import Motion

Array = NDArray[np.float64]

EFFECTORS = ("fist_left", "fist_right", "toe_tip_left", "toe_tip_right")
KICK_DEPARTURE = 0.4  # x actor height; kicks 0.64-0.87, stepping feet at most 0.33
KICK_HEIGHT = 0.4  # a kicking foot rises above mid-thigh (kicks here: 0.64-0.89)
PUNCH_DEPARTURE = 0.12
PUNCH_SPEED = 1.4  # x actor height per second; punches 1.8-4.4, steps' hands at most 1.3
DOMINANCE = 1.5  # striking hand's peak speed over the other hand's
GUARD_FIST_HEIGHT = 0.6  # median fist height of a raised guard (a standing actor's: 0.5)
STEP_TRAVEL = 0.25
STRIKE_RELATIVE_PROMINENCE = 0.5
MIN_STRIKE_GAP_S = 0.3
#: Level by contact height over actor height: high at or above 0.75 (shoulder and up),
#: low below 0.45 (below the hips), middle between.
LEVELS = ((0.75, "high"), (0.45, "middle"), (0.0, "low"))


@dataclass(frozen=True)
class Annotation:
    """What a clip shows. Sides are the fighter's own; frames index the clip; heights are
    metres above the floor (the lowest foot joint of the clip)."""

    type: str
    side: str | None
    strike_joint: str | None
    contact_frame: int | None
    support_joint: str | None
    actor_height_m: float
    level: str | None
    confidence: float
    notes: tuple[str, ...] = ()
    contact_frames: tuple[int, ...] = ()
    contact_height_m: float | None = None
    defence: str | None = None  # defences: block, slip or duck...
    zone: str | None = None  # ...what it covers: head or trunk...
    block_joint: str | None = None  # ...a one-arm block's fist joint...
    cover_frame: int | None = None  # ...and the frame it is in place

    def __post_init__(self) -> None:
        if self.type not in ("kick", "punch", "guard", "step", "defence", "other"):
            raise ValueError(f"unknown clip type {self.type!r}")
        if (self.type == "defence") != (self.defence in defences.KINDS):
            raise ValueError(f"type {self.type!r} with defence {self.defence!r}")
        if self.type == "defence" and self.zone not in defences.ZONES:
            raise ValueError(f"a defence covers the head or the trunk, not {self.zone!r}")
        if self.side not in (None, "left", "right"):
            raise ValueError(f"side must be left, right or None, got {self.side!r}")
        if not 0.0 <= self.confidence <= 1.0:
            raise ValueError(f"confidence must be in [0, 1], got {self.confidence}")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["notes"], d["contact_frames"] = list(self.notes), list(self.contact_frames)
        return d


def heading_rad(positions: Array, jm: JointMap) -> Array:
    """``(F,)`` pelvis yaw: forward is ``(sin, 0, cos)``, perpendicular to the hip line."""
    lat = positions[:, jm["hip_left"]] - positions[:, jm["hip_right"]]
    return np.arctan2(-lat[:, 2], lat[:, 0])


def to_body(vectors: Array, yaw_rad: Array) -> Array:
    """World vectors ``(F, K, 3)`` in the body frame of yaw ``(F,)`` (+X left, +Z forward)."""
    q = quat.inv(quat.yaw_rotation(yaw_rad))[:, None, :]
    return quat.apply(np.broadcast_to(q, (*vectors.shape[:-1], 4)), vectors)


def departures(positions: Array, jm: JointMap, dt_s: float) -> tuple[Array, Array, Array]:
    """``EFFECTORS`` in the body frame: rel ``(F, 4, 3)`` m, departure ``(F, 4)`` m, speed m/s."""
    ref = positions[:, jm.indices(["chest", "chest", "hips", "hips"])]
    rel = to_body(positions[:, jm.indices(EFFECTORS)] - ref, heading_rad(positions, jm))
    move = rel - np.median(rel, axis=0)
    move[..., 1] = np.maximum(move[..., 1], 0.0)  # a wind-up drops the fist: not a strike
    dep = np.linalg.norm(move, axis=-1)
    speed = np.linalg.norm(np.gradient(rel, dt_s, axis=0), axis=-1)  # F >= 2, checked
    return rel, dep, speed


def strike_frames(distance: Array, dt_s: float, min_prominence: float) -> NDArray[np.int64]:
    """Frames of the extension peaks of ``distance`` (``(F,)``), in time order: those at
    least ``min_prominence`` and half the best peak's prominence."""
    # Imported here: scipy.signal costs 0.5-0.7 s, which `sparring serve` would otherwise
    # pay before it can reject a bad flag (only annotating a capture needs it).
    from scipy.signal import find_peaks

    gap = max(1, round(MIN_STRIKE_GAP_S / dt_s))
    peaks, props = find_peaks(distance, prominence=min_prominence, distance=gap)
    if not len(peaks):
        return np.zeros(0, np.int64)
    keep = props["prominences"] >= STRIKE_RELATIVE_PROMINENCE * props["prominences"].max()
    return peaks[keep].astype(np.int64)


def contact_frame(distance: Array, dt_s: float, peaks: NDArray[np.int64]) -> int:
    """The first of ``peaks`` after the fastest outward motion of ``distance`` (else the
    farthest peak)."""
    outward = int(np.argmax(np.gradient(distance, dt_s))) if len(distance) > 1 else 0
    after = peaks[peaks >= outward]
    return int(after[0]) if len(after) else int(peaks[np.argmax(distance[peaks])])


def level_of(height_ratio: float) -> str:
    """``"high"``, ``"middle"`` or ``"low"`` for a contact height over the actor's height."""
    return next(name for floor, name in LEVELS if height_ratio >= floor)


def _margin(value: float, threshold: float) -> float:
    return float(np.clip(value / threshold - 1.0, 0.0, 1.0))


def stance_forward(positions: Array, jm: JointMap) -> Array:
    """``(3,)`` attack direction at frame 0: rear to front foot (a bladed pelvis faces about
    50 degrees off it), or the pelvis heading if the feet are side by side (75+ degrees)."""
    yaw = heading_rad(positions[:1], jm)[0]
    fwd = np.array([np.sin(yaw), 0.0, np.cos(yaw)])
    feet = positions[0, jm.sided("ankle")] * np.array([1.0, 0.0, 1.0])
    line = feet[1] - feet[0] if feet[1] @ fwd > feet[0] @ fwd else feet[0] - feet[1]
    norm = float(np.linalg.norm(line))
    if norm < 1e-9 or line @ fwd < np.cos(np.radians(75.0)) * norm:
        return fwd
    return line / norm


def step_direction(positions: Array, jm: JointMap) -> tuple[float, str]:
    """Hips travel first to last frame (metres) and its direction in the stance frame."""
    hips = positions[:, jm["hips"]]
    travel = (hips[-1] - hips[0]) * np.array([1.0, 0.0, 1.0])
    fwd = stance_forward(positions, jm)
    left = np.cross([0.0, 1.0, 0.0], fwd)
    f, sideways = float(travel @ fwd), float(travel @ left)
    if abs(sideways) > abs(f):
        return float(np.linalg.norm(travel)), "left" if sideways > 0 else "right"
    return float(np.linalg.norm(travel)), "forward" if f > 0 else "backward"


@dataclass(frozen=True)
class _Evidence:
    """Grounded positions; per strike point, departure and speed in actor heights (per s)."""

    positions: Array
    rel: Array
    dep: Array
    speed: Array
    height_m: float
    dt_s: float

    @property
    def score(self) -> Array:
        return self.speed.max(axis=0) * self.dep.max(axis=0)

    def best(self, ks: tuple[int, int]) -> tuple[int, float]:
        """The stronger of two strike points and how clearly (0 alike, 1 other still)."""
        s = self.score[list(ks)]
        k = ks[int(np.argmax(s))]
        return k, float(np.clip(2.0 * (1.0 - s.min() / max(s.max(), 1e-12)), 0.0, 1.0))


def _evidence(positions: Array, jm: JointMap, dt_s: float, height_m: float) -> _Evidence:
    p = units.grounded(positions, jm)
    rel, dep, speed = departures(p, jm, dt_s)
    return _Evidence(p, rel, dep / height_m, speed / height_m, height_m, dt_s)


def _strike(kind: str, k: int, ev: _Evidence, jm: JointMap, margin: float) -> Annotation:
    dep = ev.dep[:, k]
    floor = (KICK_DEPARTURE if kind == "kick" else PUNCH_DEPARTURE) / 2
    peaks = strike_frames(dep, ev.dt_s, floor)
    if not len(peaks):  # the clip ends at full extension
        peaks = np.array([int(np.argmax(dep))])
    cf = contact_frame(dep, ev.dt_s, peaks)
    side, other = SIDES[k % 2], SIDES[(k + 1) % 2]
    height = float(ev.positions[cf, jm[EFFECTORS[k]], 1])
    notes = [
        f"{side} {EFFECTORS[k].rsplit('_', 1)[0]} departs {dep.max():.2f} x height, "
        f"peak speed {ev.speed[:, k].max():.1f} x height/s",
        f"{len(peaks)} strike(s) at frames {peaks.tolist()}",
    ]
    move = ev.rel[cf, k] - np.median(ev.rel[:, k], axis=0)
    if kind == "punch" and move[1] > np.hypot(move[0], move[2]):
        notes.append("rising strike (moves up more than out)")
    return Annotation(
        type=kind,
        side=side,
        strike_joint=jm.strike_joint(kind, side),
        contact_frame=cf,
        support_joint=jm.names[f"toe_{other}"] if kind == "kick" else None,
        actor_height_m=ev.height_m,
        level=level_of(height / ev.height_m),
        confidence=margin,
        notes=tuple(notes),
        contact_frames=tuple(int(f) for f in peaks),
        contact_height_m=height,
    )


def _fists_up(ev: _Evidence, jm: JointMap) -> float:
    return float(np.median(ev.positions[:, jm.sided("fist"), 1]) / ev.height_m)


def _punch(ev: _Evidence, jm: JointMap) -> Annotation | None:
    k, side_margin = ev.best((0, 1))
    dep, speed = float(ev.dep[:, k].max()), float(ev.speed[:, k].max())
    if dep < PUNCH_DEPARTURE or speed < PUNCH_SPEED:
        return None
    margin = min(side_margin, _margin(dep, PUNCH_DEPARTURE), _margin(speed, PUNCH_SPEED))
    dominant = speed >= DOMINANCE * float(ev.speed[:, 1 - k].max())
    if dominant or _fists_up(ev, jm) >= GUARD_FIST_HEIGHT:
        return _strike("punch", k, ev, jm, margin)
    return None


def _still(kind: str, ev: _Evidence, side: str | None, margin: float, note: str) -> Annotation:
    return Annotation(
        type=kind,
        side=side,
        strike_joint=None,
        contact_frame=None,
        support_joint=None,
        actor_height_m=ev.height_m,
        level=None,
        confidence=margin,
        notes=(note,),
    )


def _defence(ev: _Evidence, jm: JointMap) -> Annotation | None:
    left = np.cross([0.0, 1.0, 0.0], stance_forward(ev.positions, jm))
    body = defences.Body(ev.positions, jm, ev.height_m, ev.dt_s, ev.speed[:, :2], left)
    d = defences.recognise(body)
    if d is None:
        return None
    return Annotation(
        type="defence",
        side=d.side,
        strike_joint=None,
        contact_frame=None,
        support_joint=None,
        actor_height_m=ev.height_m,
        level=None,
        confidence=d.margin,
        notes=(d.note,),
        defence=d.defence,
        zone=d.zone,
        block_joint=jm.names[d.fist] if d.fist else None,
        cover_frame=d.cover_frame,
    )


def _no_strike(ev: _Evidence, jm: JointMap) -> Annotation:
    travel, direction = step_direction(ev.positions, jm)
    if travel >= STEP_TRAVEL * ev.height_m:
        side = direction if direction in ("left", "right") else None
        margin = _margin(travel, STEP_TRAVEL * ev.height_m)
        return _still("step", ev, side, margin, f"hips travel {travel:.2f} m {direction}")
    up = _fists_up(ev, jm)
    note = f"median fist height {up:.2f} x height, hips travel {travel:.2f} m"
    if up >= GUARD_FIST_HEIGHT:
        return _still("guard", ev, None, _margin(up, GUARD_FIST_HEIGHT), note)
    return _still("other", ev, None, _margin(GUARD_FIST_HEIGHT, up), note)


def annotate_positions(
    positions_m: Array, dt_s: float, jm: JointMap, actor_height_m: float
) -> Annotation:
    """Annotate a clip from world joint positions ``(F, J, 3)`` (metres, Y up)."""
    p = np.asarray(positions_m, dtype=np.float64)
    if p.ndim != 3 or p.shape[-1] != 3 or len(p) < 2:
        raise ValueError(f"positions have shape {p.shape}, expected (F >= 2, J, 3)")
    if not (actor_height_m > 0.0 and dt_s > 0.0):
        raise ValueError("actor_height_m and dt_s must be positive")
    ev = _evidence(p, jm, dt_s, actor_height_m)
    foot, foot_margin = ev.best((2, 3))
    dep = float(ev.dep[:, foot].max())
    rise = float(ev.positions[:, jm[EFFECTORS[foot]], 1].max()) / actor_height_m
    if dep >= KICK_DEPARTURE and rise >= KICK_HEIGHT:
        margin = min(foot_margin, _margin(dep, KICK_DEPARTURE), _margin(rise, KICK_HEIGHT))
        return _strike("kick", foot, ev, jm, margin)
    return _defence(ev, jm) or _punch(ev, jm) or _no_strike(ev, jm)


def annotate(motion: Motion, jm: JointMap | None = None) -> Annotation:
    """Annotate a clip read in metres (``bvh.read(path, scale=units.guess_scale_file(path))``)."""
    jm = joint_map.detect(motion.skeleton) if jm is None else jm
    p = kinematics.positions(motion)
    height = joint_map.standing_height_m(motion.skeleton, jm, p, units.floor_m(p, jm))
    return annotate_positions(p, motion.frame_time_s, jm, height)


def one_sided(ann: Mapping[str, Any]) -> bool:
    """Whether an annotation (``Annotation.to_dict`` or a file's entry) has a side."""
    return ann.get("side") in SIDES


def mirrored(ann: Mapping[str, Any], partners: Mapping[str, str]) -> dict[str, Any]:
    """The annotation of a clip's mirrored copy: side and joints exchanged
    (``partners``: joint name -> its side partner, ``mirror.partner_names``)."""
    out = dict(ann)
    side = out.get("side")
    out["side"] = {"left": "right", "right": "left"}.get(str(side), side)
    for key in ("strike_joint", "support_joint", "block_joint"):
        if out.get(key):
            out[key] = partners.get(out[key], swap_side_name(out[key]))
    out["notes"] = [*out.get("notes", ()), f"mirrored copy of a {side} clip"]
    return out
