"""The whole strike offline: guard at the origin -> search -> adaptation -> guard.

Used by ``sparring strike`` and the accuracy tests. The fighter stands in the
built-in guard on the character, at the origin, facing +Z; the search picks a clip
and the yaw/shift that aligns it to that posture; the clip is encoded on the actor
(or on a capture's own body, through its joint map), adapted onto the character
with its feet planted where the guard has them, and joined to the guard before
and after by inertialisation; no joint ends under the floor (``lifted``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sparring.server.adapt import blend, capture, feet, footing, pipeline
from sparring.server.adapt import body as bd
from sparring.server.adapt import representation as rp
from sparring.server.motion import bvh, joint_map, kinematics, quat, units
from sparring.server.motion.characters import Character
from sparring.server.motion.motion import Motion
from sparring.server.motion.skeleton import Skeleton

Array = NDArray[np.float64]
GUARD = "guard"
LEAD_FRAMES = 10
TAIL_FRAMES = 30  # room for a settling step per foot (footing.SETTLE_S each)


@dataclass(frozen=True, eq=False)
class Clip:
    """A source clip on the humanoid topology: poses, contacts, its body, and its
    annotated support foot (0 left, 1 right) if its annotation names one."""

    gpos_m: Array
    grot: Array
    body: bd.Body
    frame_time_s: float
    support: int | None = None

    def planted(self) -> NDArray[np.bool_]:
        return feet.detect(feet.toe_bases(self.gpos_m), self.frame_time_s)

    def moved(self, yaw_rad: float, shift_m: Array) -> Clip:
        """The clip turned by ``yaw_rad`` about +Y, then shifted (the search's alignment)."""
        q = quat.yaw_rotation(np.float64(yaw_rad))
        g = quat.apply(q, self.gpos_m) + np.asarray(shift_m) * np.array([1.0, 0, 1])
        return Clip(g, quat.mul(q, self.grot), self.body, self.frame_time_s, self.support)


def clip_of(motion: Motion) -> Clip:
    """A humanoid motion as is, or a capture through its detected joint map."""
    if motion.skeleton.names == bd.reference_skeleton().names:
        grot, gpos = kinematics.forward(motion.skeleton, motion.lrot, motion.lpos_m)
        return Clip(gpos, grot, bd.body_of(motion.skeleton), motion.frame_time_s)
    gpos, grot, body = capture.to_humanoid(motion, joint_map.detect(motion.skeleton))
    return Clip(gpos, grot, body, motion.frame_time_s)


def supported_clip(motion: Motion, support_joint: str | None) -> Clip:
    """``clip_of(motion)`` with its annotated support foot (None: detected)."""
    c = clip_of(motion)
    return Clip(c.gpos_m, c.grot, c.body, c.frame_time_s, pipeline.side_of(support_joint))


def load_clip(name: str, folder: str | None) -> Clip:
    """Clip ``name`` from the built-in library (with its annotated support foot), or
    ``folder/name.bvh`` (any unit)."""
    if folder is None:
        from sparring.server.library import catalog

        return supported_clip(catalog.load_motion(name), catalog.clip_info(name).support_joint)
    path = Path(folder) / f"{name}.bvh"
    return clip_of(bvh.read(path, scale=units.guess_scale_file(path)))


def guard_on(character: Character, n_frames: int) -> tuple[Array, Array, Array]:
    """The built-in guard's first frames on ``character``: local rotations, root
    positions ``(n, 3)``, and the balls of its feet ``(2, 3)``."""
    g = load_clip(GUARD, None)
    body = bd.body_of(character.skeleton)
    rep = rp.encode(g.gpos_m[:n_frames], g.grot[:n_frames], g.body)
    planted = np.ones((n_frames, 2), dtype=bool)
    posed = pipeline.dc.decode(rep, body, pipeline.plan_feet(rep, body, planted))
    lrot, lpos = pipeline.dc.local(posed, body)
    return lrot, lpos[:, 0], feet.toe_bases(posed.gpos_m[0])


def lifted(skeleton: Skeleton, lrot: Array, root_m: Array) -> Array:
    """Root positions ``(F, 3)`` raised, frame by frame, by the depth of the lowest joint
    under the floor. The solved strike keeps every foot joint above the floor itself;
    this catches the blends, whose decaying rotation offsets can swing a toe under it
    (a frame lifted is a foot floating by that depth: blends that plan the feet are
    the real fix)."""
    lpos = np.broadcast_to(skeleton.offsets_m, (*lrot.shape[:-1], 3)).copy()
    lpos[:, 0] = root_m
    lowest = kinematics.forward(skeleton, lrot, lpos)[1][..., 1].min(axis=-1)
    out = np.array(root_m, dtype=np.float64)
    out[:, 1] += np.maximum(-lowest, 0.0)
    return out


@dataclass(frozen=True, eq=False)
class Result:
    """The whole motion (guard, strike, guard) on the character, the adapted strike,
    its contact frame in ``motion``, the support foot, the clip frame it started
    from, and the wall time of the adaptation alone (``pipeline.adapt``), seconds."""

    motion: Motion
    strike: pipeline.Strike
    contact_frame: int
    support: int
    start_frame: int
    adapt_s: float = 0.0


def run(
    clip: Clip, start: int, contact: int, order: str, target_m: Array, character: Character
) -> Result:
    """Guard, the clip from ``start`` adapted to hit ``target_m`` at ``contact``, guard."""
    lead_rot, lead_root, start_feet = guard_on(character, LEAD_FRAMES)
    planted = clip.planted()
    support = pipeline.support_side(order, planted, start, contact, clip.support)
    begin = pipeline.strike_begin(planted, support, start, contact, clip.frame_time_s)
    end = pipeline.strike_end(len(clip.gpos_m), begin, contact, clip.frame_time_s)
    rep = rp.encode_clip(clip.gpos_m[begin:end], clip.grot[begin:end], clip.body)
    body = bd.body_of(character.skeleton)
    t0 = time.perf_counter()  # the offline driver times the adaptation for its report
    s = pipeline.adapt(
        rep, planted[begin:end], body, order, target_m, contact - begin, start_feet, support
    )
    adapt_s = time.perf_counter() - t0
    dt = clip.frame_time_s
    blend_s = min(blend.BLEND_S, 0.8 * (contact - begin) * dt)
    lrot, root = blend.inertialize(
        lead_rot[-2:], lead_root[-2:], s.lrot, s.lpos_m[:, 0], dt, blend_s
    )
    tail_rot, tail_root, _ = guard_on(character, TAIL_FRAMES)
    tail_root = tail_root + (root[-1] - tail_root[0]) * np.array([1.0, 0, 1])  # guard in place
    tail_rot, tail_root = blend.inertialize(lrot[-2:], root[-2:], tail_rot, tail_root, dt)
    all_rot = np.concatenate((lead_rot, lrot, tail_rot))
    all_root = np.concatenate((lead_root, root, tail_root))
    # The adapted strike plants its own feet; the guard's are held through the blends only.
    strike_planted = feet.detect(feet.toe_bases(s.gpos_m), dt)
    strike_planted[int(np.ceil(blend_s / dt)) :] = False
    guard = np.ones((LEAD_FRAMES, 2), bool), np.ones((len(tail_rot), 2), bool)
    planted = np.concatenate((guard[0], strike_planted, guard[1]))
    in_guard = np.arange(len(all_rot)) >= LEAD_FRAMES + len(lrot)
    all_rot = footing.hold(character.skeleton, all_rot, all_root, planted, dt, in_guard)
    all_root = lifted(character.skeleton, all_rot, all_root)
    motion = Motion.from_root(character.skeleton, all_root, all_rot, dt)
    return Result(motion, s, LEAD_FRAMES + contact - begin, support, begin, adapt_s)
