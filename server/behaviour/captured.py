"""A database's captured defences, adapted onto a character and timed to stop a punch.

Each defence clip of a database (type ``"defence"``, ``search.clips.DefenceInfo``) goes
through the adaptation module as a whole clip, with no target (``adapt``: encoded on the
performer's body, decoded onto the character's, feet planted where the capture plants
them). The fighter defends from the built-in guard, facing +Z with its left foot ahead:
a capture in the other stance is mirrored (``stance``, ``in_guard_stance``), then turned
from its facing to +Z with its first pelvis over the origin, and its planted feet start
where the guard has the character's (``adapt.feet.plan`` with the guard's balls of the
feet).
It is then timed as played (``captured_timing``: from the guard, its approach
time-warped by ``defence.warp`` to the speed limits, kept in place) and described for
the chooser at its cover frame (``defending.cover_at``): a one-arm block by its arm, a
two-arm block once per arm (the fist that is fitted onto the strike's path by
``covering``; the other stays as captured).

Runs where the planner does (``Planner.defences``), once per character, never on the tick.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from sparring.server.adapt import body as bd
from sparring.server.adapt import decode as dc
from sparring.server.adapt import offline, pipeline
from sparring.server.adapt import representation as rp
from sparring.server.behaviour import captured_timing as tm
from sparring.server.behaviour.defending import cover_at
from sparring.server.defence import choose
from sparring.server.motion import kinematics, mirror, quat
from sparring.server.motion.characters import Character
from sparring.server.motion.motion import Motion
from sparring.server.motion.skeleton import Skeleton
from sparring.server.search import features, store
from sparring.server.search.database import ClipInfo, Database

Array = NDArray[np.float64]
FISTS = {"left": "LeftFist", "right": "RightFist"}
#: How far a fighter's pelvis turns from its facing, towards the rear (accad-male2: the
#: straight strikes' facing is 30-78 degrees off the pelvis heading at their start).
BLADE_RAD = np.radians(50.0)


@dataclass(frozen=True, eq=False)
class CapturedDefence:
    """One captured defence on one character, ready to play.

    motion: on the character's skeleton, in the root frame it starts from (the guard's:
    floor under the pelvis at the origin, facing +Z), ``captured_timing.OUT_DT_S``
    apart. covers: its ``choose.Cover`` per blocking arm (one for evasions). approach_s,
    warped_s: the captured and the played time from the first frame to the cover frame.
    peak_m_s: the fastest joint of the played motion (central differences at 60 Hz).
    planted: ``(N, 2)`` per frame of ``motion``, whether its left and right foot stand
    (both throughout: the fighter defends in place): the fighter holds them there
    (``adapt.footing``) rather than detect them on the warped motion, whose fast
    approach reads as feet in the air.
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
    rep = rp.encode_clip(clip.gpos_m, clip.grot, clip.body)
    plan = pipeline.plan_feet(rep, body, clip.planted(), start_feet_m)
    lrot, lpos = dc.local(dc.decode(rep, body, plan), body)
    return Motion.from_root(character.skeleton, lpos[:, 0], lrot, clip.frame_time_s)


def fists(info: ClipInfo) -> tuple[str | None, ...]:
    """The fists a defence may fit onto a path: a one-arm block's, both of a two-arm
    block's, none (one ``None``) for an evasion."""
    if info.defence != "block":
        return (None,)
    return (FISTS[info.side],) if info.block_joint and info.side in FISTS else tuple(FISTS.values())


def key_joints(info: ClipInfo, skel: Skeleton) -> list[int]:
    """What a defence brings into place: its blocking fists and forearms, or the head."""
    names = [n for f in fists(info) if f for n in (f, f.replace("Fist", "ForeArm"))]
    return [skel.index(n) for n in names or ["Head"]]


def defence_on(
    info: ClipInfo, motion: Motion, character: Character, guard: tm.GuardStart
) -> CapturedDefence:
    """Database defence ``info`` (its capture ``motion``) adapted, warped and described on
    ``character``, from its ``guard`` and in its stance."""
    lead_left = bool(guard.feet_m[0, 2] > guard.feet_m[1, 2])
    motion, info, facing = in_guard_stance(motion, info, lead_left)
    assert info.cover_frame is not None and info.defence and info.zone
    on_body = adapted(facing_forward(offline.clip_of(motion), facing), character, guard.feet_m)
    key = key_joints(info, character.skeleton)
    played, timing = tm.timed(on_body, info.cover_frame, guard, key, info.defence == "duck")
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
        tm.peak_speed_m_s(played),
        planted,
    )


def defences_on(
    db: Database, motion: Callable[[str], Motion], character: Character
) -> tuple[CapturedDefence, ...]:
    """Every defence clip of ``db`` (``motion``: a clip's capture by name) on ``character``,
    by name (a clip and its mirrored copy in the guard's stance give one)."""
    infos = sorted((c for c in db.clips if c.kind == "defence" and c.cover_frame is not None),
                   key=lambda c: c.name)  # fmt: skip
    guard = tm.GuardStart(*offline.guard_on(character, 1))
    out: dict[str, CapturedDefence] = {}
    for info in infos:
        d = defence_on(info, motion(info.name), character, guard)
        out.setdefault(d.name, d)
    return tuple(out[name] for name in sorted(out))
