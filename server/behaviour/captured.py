"""A database's captured defences, adapted onto a character and timed to stop a punch.

Each defence clip of a database (type ``"defence"``, ``search.clips.DefenceInfo``) goes
through the adaptation module as a whole clip, with no target (``adapt``: encoded on the
performer's body, decoded onto the character's, feet planted where the capture plants
them). The fighter defends from the built-in guard, facing +Z with its left foot ahead:
a capture in the other stance is mirrored (``stance``, ``in_guard_stance``), then turned
from its facing to +Z with its first pelvis over the origin, and its planted feet start
where the guard has the character's (``adapt.feet.plan`` with the guard's balls of the
feet).
Its approach is then time-warped (``defence.warp``) and the whole resampled at
``OUT_DT_S``, and it is described for the chooser at its cover frame (``defending.
cover_at``): a one-arm block by its arm, a two-arm block once per arm (the fist that is
fitted onto the strike's path by ``covering``; the other stays as captured).

Runs where the planner does (``Planner.defences``), once per character, never on the tick.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from sparring.server.adapt import blend, offline, pipeline
from sparring.server.adapt import body as bd
from sparring.server.adapt import decode as dc
from sparring.server.adapt import representation as rp
from sparring.server.behaviour.defending import cover_at
from sparring.server.defence import choose, warp
from sparring.server.motion import kinematics, mirror, quat, sampling
from sparring.server.motion import legs as lg
from sparring.server.motion.characters import Character
from sparring.server.motion.motion import Motion
from sparring.server.search import features, store
from sparring.server.search.database import ClipInfo, Database

Array = NDArray[np.float64]
OUT_DT_S = 1.0 / 120.0  # the warped approach lasts a few ticks: sampled finer than them
FISTS = {"left": "LeftFist", "right": "RightFist"}
#: How far a fighter's pelvis turns from its facing, towards the rear (accad-male2: the
#: straight strikes' facing is 30-78 degrees off the pelvis heading at their start).
BLADE_RAD = np.radians(50.0)
REACH = 0.97  # of a leg's length: a hip stays this near its planted ankle (a knee kept bent)


@dataclass(frozen=True, eq=False)
class CapturedDefence:
    """One captured defence on one character, ready to play.

    motion: on the character's skeleton, in the root frame it starts from (the guard's:
    floor under the pelvis at the origin, facing +Z), ``OUT_DT_S`` apart. covers: its
    ``choose.Cover`` per blocking arm (one for evasions). approach_s, warped_s: the
    captured and the played time from the first frame to the cover frame. peak_m_s: the
    fastest joint of the played motion (central differences at 60 Hz). planted: ``(N, 2)``
    per frame of ``motion``, whether its left and right foot stand (the capture's contacts
    through the warp; both throughout for blocks and slips, which keep the fighter in
    place): the fighter holds them there (``adapt.footing``) rather than detect them on
    the warped motion, whose fast approach reads as feet in the air.
    """

    name: str
    motion: Motion
    covers: tuple[choose.Cover, ...]
    approach_s: float
    warped_s: float
    peak_m_s: float
    planted: NDArray[np.bool_]

    def __post_init__(self) -> None:
        if not self.covers or any(c.clip != self.name for c in self.covers):
            raise ValueError(f"{self.name}: its covers must name it")
        if self.planted.shape != (self.motion.n_frames, 2):
            raise ValueError(f"{self.name}: planted {self.planted.shape}, {self.motion.n_frames}")


@dataclass(frozen=True, eq=False)
class GuardStart:
    """The built-in guard's first frame on a character (``offline.guard_on``): local
    rotations ``(1, J, 4)``, root ``(1, 3)`` and balls of the feet ``(2, 3)`` (left,
    right), root frame, metres."""

    lrot: Array
    root_m: Array
    feet_m: Array

    def __post_init__(self) -> None:
        if self.lrot.shape[0] != 1 or self.root_m.shape != (1, 3) or self.feet_m.shape != (2, 3):
            raise ValueError(f"guard {self.lrot.shape} {self.root_m.shape} {self.feet_m.shape}")


def stance(motion: Motion) -> tuple[float, bool]:
    """A capture's facing yaw at its first frame (rad) and whether its left foot leads.

    The facing is the pelvis heading turned ``BLADE_RAD`` towards the lead foot's side (a
    fighter stands bladed, the lead hip forward); the lead foot is the one ahead along the
    pelvis heading. On accad-male2 this gives the straight strikes' and kicks' facing
    (towards their strike point) within 20 degrees; its defences face the lab's +Z within
    12 degrees, all from a right-lead stance.
    """
    gpos = kinematics.positions(motion.frames(0, 1))[0]
    roles = features.role_joints(motion.skeleton)
    heading = float(features.heading_rad(gpos, motion.skeleton, roles))
    ahead = np.array([np.sin(heading), 0.0, np.cos(heading)])
    toe = [gpos[motion.skeleton.index(roles[f"toe_{side}"])] for side in ("left", "right")]
    lead_left = bool((toe[0] - toe[1]) @ ahead > 0.0)
    return heading + (BLADE_RAD if lead_left else -BLADE_RAD), lead_left


def in_guard_stance(
    motion: Motion, info: ClipInfo, lead_left: bool
) -> tuple[Motion, ClipInfo, float]:
    """The capture with the guard's lead foot (``lead_left``): as it is, or mirrored across
    its sagittal plane (its arm and side exchanged, named ``<clip>~mirror``); with its
    facing yaw."""
    facing, left = stance(motion)
    if left == lead_left:
        return motion, info, facing
    flipped = mirror.mirror(motion, mirror.Plane(facing, (0.0, 0.0)))
    partners = mirror.partner_names(motion.skeleton)
    side = {"left": "right", "right": "left"}.get(str(info.side), info.side)
    joint = info.block_joint and partners.get(info.block_joint, info.block_joint)
    name = info.name + store.MIRROR_SUFFIX
    return flipped, replace(info, name=name, side=side, block_joint=joint), facing


def facing_forward(clip: offline.Clip, facing_rad: float) -> offline.Clip:
    """``clip`` turned from ``facing_rad`` to +Z, its first pelvis over the origin."""
    turn = quat.yaw_rotation(np.float64(-facing_rad))
    pelvis = quat.apply(turn, clip.gpos_m[0, 0])
    return clip.moved(-facing_rad, -pelvis * np.array([1.0, 0.0, 1.0]))


def adapted(clip: offline.Clip, character: Character, start_feet_m: Array) -> Motion:
    """The whole ``clip`` on ``character``, its planted feet held (``(2, 3)`` balls of the
    feet where the contacts under way at frame 0 stand), at the clip's frame time."""
    body = bd.body_of(character.skeleton)
    rep = rp.encode(clip.gpos_m, clip.grot, clip.body)
    plan = pipeline.plan_feet(rep, body, clip.planted(), start_feet_m)
    lrot, lpos = dc.local(dc.decode(rep, body, plan), body)
    return Motion.from_root(character.skeleton, lpos[:, 0], lrot, clip.frame_time_s)


def resampled(motion: Motion, frames: Array, dt_s: float) -> Motion:
    """``motion`` at fractional ``frames`` ``(N,)`` (lerp / slerp), ``dt_s`` apart."""
    i = np.clip(np.floor(frames).astype(np.int64), 0, motion.n_frames - 2)
    a = np.clip(frames - i, 0.0, 1.0)
    root = motion.root_pos_m[i] + a[:, None] * (motion.root_pos_m[i + 1] - motion.root_pos_m[i])
    weights = np.broadcast_to(a[:, None], (len(i), motion.skeleton.n_joints))
    lrot = quat.normalize(quat.slerp(motion.lrot[i], motion.lrot[i + 1], weights))
    return Motion.from_root(motion.skeleton, root, lrot, dt_s)


def peak_speed_m_s(motion: Motion, dt_s: float = 1.0 / 60.0) -> float:
    """The fastest joint of ``motion`` sampled ``dt_s`` apart (central differences)."""
    step = max(1, round(dt_s / motion.frame_time_s))
    g = kinematics.positions(motion)[::step]
    if len(g) < 3:
        return 0.0
    return float(np.linalg.norm(g[2:] - g[:-2], axis=-1).max() / (2 * step * motion.frame_time_s))


def fists(info: ClipInfo) -> tuple[str | None, ...]:
    """The fists a defence may fit onto a path: a one-arm block's, both of a two-arm
    block's, none (one ``None``) for an evasion."""
    if info.defence != "block":
        return (None,)
    return (FISTS[info.side],) if info.block_joint and info.side in FISTS else tuple(FISTS.values())


def from_guard(motion: Motion, guard: GuardStart, blend_s: float) -> Motion:
    """``motion`` starting from the guard's pose, the difference faded out over
    ``blend_s`` (``adapt.blend.inertialize``; the guard at rest)."""
    still_rot = np.repeat(guard.lrot[:1], 2, axis=0)
    still_root = np.repeat(guard.root_m[:1], 2, axis=0)
    lrot, root = blend.inertialize(
        still_rot, still_root, motion.lrot, motion.root_pos_m, motion.frame_time_s, blend_s
    )
    lrot = quat.normalize(lrot)
    # The fading offsets can swing a toe under the floor: the whole body is lifted there.
    root = offline.lifted(motion.skeleton, lrot, root)
    return Motion.from_root(motion.skeleton, root, lrot, motion.frame_time_s)


def in_place(motion: Motion, frame: int) -> Motion:
    """``motion`` with its root back over its first frame's by the end: the horizontal
    offset it has at ``frame`` fades out (smoothstep) to the end, and stays out.

    Blocks and slips fade it from their cover frame, over the hold and the return (a
    block's weight shift, kept, left the fighter 3-4 cm off per defence, so later blocks
    needed larger fits). Ducks from their first frame: the performer's 0.55-0.7 m step
    aside, squeezed into the warped approach, moved the root at 5-7 m/s (4 allowed), so
    the fighter ducks where it stands, both feet on the guard's spots.
    """
    root = motion.root_pos_m.copy()
    k = np.arange(motion.n_frames) - frame
    gone = sampling.smoothstep(np.clip(k / max(motion.n_frames - 1 - frame, 1), 0.0, 1.0))
    if frame == 0:
        gone = np.ones(motion.n_frames)
    root -= gone[:, None] * (root - root[:1]) * np.array([1.0, 0.0, 1.0])
    return Motion.from_root(motion.skeleton, root, motion.lrot, motion.frame_time_s)


def within_reach(motion: Motion, guard: GuardStart) -> Motion:
    """``motion`` with its root lowered where a hip is farther than ``REACH`` of the leg's
    length from the guard's ankle on that side (the fighter holds both feet on the guard's
    spots: a slip's pelvis swinging off them pulled the rear ball along, 1-2 cm a slip)."""
    skel = motion.skeleton
    legs = lg.leg_joints(skel)
    reach = REACH * (np.linalg.norm(skel.offsets_m[legs[:, 1]], axis=-1)
                     + np.linalg.norm(skel.offsets_m[legs[:, 2]], axis=-1))  # fmt: skip
    ankle = lg.forward(skel, guard.root_m[0], guard.lrot[0])[1][legs[:, 2]]  # (2, 3)
    hip = kinematics.positions(motion)[:, legs[:, 0]]  # (F, 2, 3)
    d = hip - ankle
    level = np.sqrt(np.maximum(reach**2 - d[..., 0] ** 2 - d[..., 2] ** 2, 0.0))
    drop = np.maximum(d[..., 1] - level, 0.0).max(axis=1)
    root = motion.root_pos_m - drop[:, None] * np.array([0.0, 1.0, 0.0])
    return Motion.from_root(skel, root, motion.lrot, motion.frame_time_s)


def timed(on_body: Motion, cover: int, guard: GuardStart) -> tuple[Motion, warp.Warp]:
    """``on_body`` (captured speed) as played: from the guard, its approach warped so the
    fastest joint of the played approach peaks at ``warp.PEAK_M_S`` (the lead arc's bound
    first, then scaled by the peak it gives: speeds go as one over the time)."""
    steps = warp.lead_steps(kinematics.positions(on_body))
    dt = on_body.frame_time_s
    t_s = warp.first_guess_s(steps, warp.still_before(steps, cover), cover)
    for _ in range(2):
        timing = warp.warp(steps, cover, t_s, dt, OUT_DT_S)
        played = from_guard(resampled(on_body, timing.source_frame, OUT_DT_S), guard,
                            timing.warped_s)  # fmt: skip
        approach = played.frames(0, timing.cover + 1)
        t_s = timing.warped_s * peak_speed_m_s(approach) / warp.PEAK_M_S
    return played, timing


def defence_on(
    info: ClipInfo, motion: Motion, character: Character, guard: GuardStart
) -> CapturedDefence:
    """Database defence ``info`` (its capture ``motion``) adapted, warped and described on
    ``character``, from its ``guard`` and in its stance."""
    lead_left = bool(guard.feet_m[0, 2] > guard.feet_m[1, 2])
    motion, info, facing = in_guard_stance(motion, info, lead_left)
    assert info.cover_frame is not None and info.defence and info.zone
    on_body = adapted(facing_forward(offline.clip_of(motion), facing), character, guard.feet_m)
    played, timing = timed(on_body, info.cover_frame, guard)
    played = in_place(played, 0 if info.defence == "duck" else timing.cover)
    played = within_reach(played, guard)
    planted = np.ones((played.n_frames, 2), dtype=bool)  # where the guard has them
    covers = tuple(
        cover_at(info.name, info.defence, info.zone, fist, played, timing.cover, character)
        for fist in fists(info)
    )
    return CapturedDefence(
        info.name,
        played,
        covers,
        timing.approach_s,
        timing.warped_s,
        peak_speed_m_s(played),
        planted,
    )


def defences_on(
    db: Database, motion: Callable[[str], Motion], character: Character
) -> tuple[CapturedDefence, ...]:
    """Every defence clip of ``db`` (``motion``: a clip's capture by name) on ``character``,
    by name (a clip and its mirrored copy in the guard's stance give one)."""
    infos = sorted((c for c in db.clips if c.kind == "defence" and c.cover_frame is not None),
                   key=lambda c: c.name)  # fmt: skip
    guard = GuardStart(*offline.guard_on(character, 1))
    out: dict[str, CapturedDefence] = {}
    for info in infos:
        d = defence_on(info, motion(info.name), character, guard)
        out.setdefault(d.name, d)
    return tuple(out[name] for name in sorted(out))
