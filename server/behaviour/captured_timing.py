"""A captured defence on a character, timed as played: from the guard, in time, in place.

``captured`` hands over a defence decoded onto the character at its captured speed;
here it becomes what the fighter plays (``played``): resampled along ``defence.warp``'s
time-warp at ``OUT_DT_S``, starting from the built-in guard's pose (``from_guard``: the
difference inertialised out over the approach), its root kept over the guard's spot
(``in_place``) and its hips within reach of the planted feet (``within_reach``).

``timed`` picks the approach's length: from where the defence's key joints (its blocking
fists and forearms, or the head) start closing on their cover places (``warp.
closing_from``: a performer's wind-up and the first ``1 - warp.CLOSING_SHARE`` of the
way are left to the fade from the guard, which goes the short way), as short as the
played motion allows: its fastest joint at ``PEAK_M_S``, its pelvis at ``ROOT_PEAK_M_S``
(both measured on the motion as finally played, hips lowered and root held in place).

Pure: motions in, motions out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.adapt import blend, offline
from sparring.server.defence import warp
from sparring.server.motion import kinematics, quat, sampling
from sparring.server.motion import legs as lg
from sparring.server.motion.motion import Motion

Array = NDArray[np.float64]
OUT_DT_S = 1.0 / 120.0  # the warped approach lasts a few ticks: sampled finer than them
REACH = 0.97  # of a leg's length: a hip stays this near its planted ankle (a knee kept bent)
#: The played approach's fastest joint, m/s: under the 15 m/s a body may reach, with room
#: for the block's fist fitted onto the path (``covering``) and the fade from the pose shown.
PEAK_M_S = 13.5
#: The played approach's pelvis, m/s: under the 4 m/s allowed, with room for the same.
ROOT_PEAK_M_S = 3.5
ITERATIONS = 4  # of the length's rescaling: the speeds go as one over it, nearly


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


def root_speed_m_s(motion: Motion, dt_s: float = 1.0 / 60.0) -> float:
    """The pelvis's fastest of ``motion`` sampled ``dt_s`` apart (central differences)."""
    step = max(1, round(dt_s / motion.frame_time_s))
    r = motion.root_pos_m[::step]
    if len(r) < 3:
        return 0.0
    return float(np.linalg.norm(r[2:] - r[:-2], axis=-1).max() / (2 * step * motion.frame_time_s))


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


def played_as(
    on_body: Motion, timing: warp.Warp, guard: GuardStart, duck: bool
) -> Motion:  # fmt: skip
    """``on_body`` along ``timing``: from the guard, in place (a ``duck`` from its first
    frame, else from its cover), hips within reach of the guard's feet."""
    moved = resampled(on_body, timing.source_frame, OUT_DT_S)
    played = in_place(from_guard(moved, guard, timing.warped_s), 0 if duck else timing.cover)
    return within_reach(played, guard)


def key_gap_m(gpos_m: Array, key: list[int], cover: int) -> Array:
    """``(F,)`` per frame, how far the farthest ``key`` joint is from where it is at
    ``cover`` (positions ``(F, J, 3)``), metres."""
    return np.asarray(np.linalg.norm(gpos_m[:, key] - gpos_m[cover, key], axis=-1).max(axis=1))


def timed(
    on_body: Motion, cover: int, guard: GuardStart, key: list[int], duck: bool
) -> tuple[Motion, warp.Warp]:
    """``on_body`` (captured speed; cover frame ``cover``; ``key`` joints) as played, its
    approach as short as ``PEAK_M_S`` and ``ROOT_PEAK_M_S`` allow (``played_as``): the
    lead arc's bound first, then rescaled by the speeds it gives."""
    gpos = kinematics.positions(on_body)
    steps = warp.lead_steps(gpos)
    start = warp.closing_from(key_gap_m(gpos, key, cover), cover, warp.still_before(steps, cover))
    t_s = warp.first_guess_s(steps, start, cover)
    for _ in range(ITERATIONS):
        timing = warp.warp(steps, cover, t_s, on_body.frame_time_s, OUT_DT_S, start)
        played = played_as(on_body, timing, guard, duck)
        # At the output rate, with the frames round the cover: a fade-led approach of a
        # frame or two must not hide its speed between 60 Hz samples.
        approach = played.frames(0, min(timing.cover + 3, played.n_frames))
        peak = peak_speed_m_s(approach, OUT_DT_S) / PEAK_M_S
        over = max(peak, root_speed_m_s(approach, OUT_DT_S) / ROOT_PEAK_M_S)
        t_s = timing.warped_s * over
    return played, timing
