"""The fade from the last pose shown into the clip the fighter starts (a step, the guard,
a strike, a defence): an offset that fades out while the new clip plays on.

The offset is the last pose shown relative to the new clip's pose at the fade's first
tick: the root's position added, each joint's rotation pre-multiplied; it fades by a
smoothstep over the fade's length, as an inertialisation does. A cross-fade towards the
moving clip held the body back from the clip's own motion.

The arms may take longer than the rest (``Fade.lengthen_arms``, for steps and the guard):
the upper body's offset then fades over as long as its largest joint gap needs at
``ARMS_M_S`` on average (at most ``MAX_ARMS_S``), while the legs and root keep the fade's own length
so a foot the new clip lifts is not dragged by a fading offset. A step out of a strike's
recovery otherwise swung a fist back to the guard at 15.7 m/s.

Pure state and arrays; time is ``now_s``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import pose_kernels, quat, sampling
from sparring.server.motion.skeleton import Skeleton

ARMS_M_S = 1.5
MAX_ARMS_S = 0.4


@dataclass
class Fade:
    """One fade: from ``start``, beginning ``t0_s``, ``length_s`` long; ``base`` the new
    clip's pose it is an offset from (None until the first tick takes it)."""

    start: sampling.Pose
    t0_s: float
    length_s: float
    base: sampling.Pose | None = None
    lengthen_arms: bool = False
    arms_s: float | None = None  # the upper body's length, set on the first tick

    def apply(
        self, pose: sampling.Pose, now_s: float, skel: Skeleton, upper: NDArray[np.bool_]
    ) -> tuple[sampling.Pose, bool]:
        """``pose`` (the new clip's, world) with the fading offset, and whether the fade
        is over; ``upper`` ``(J,)`` the joints whose fade may be longer."""
        if self.base is None:
            self.base = pose
        if self.arms_s is None:
            self.arms_s = self.length_s
            if self.lengthen_arms:
                self.arms_s = arms_fade_s(skel, self.start, self.base, upper, self.length_s)
        w = float(sampling.smoothstep((now_s - self.t0_s) / self.length_s))
        w_arms = float(sampling.smoothstep((now_s - self.t0_s) / self.arms_s))
        return offset(pose, self.start, self.base, w, w_arms, upper), min(w, w_arms) >= 1.0


def arms_fade_s(
    skel: Skeleton, start: sampling.Pose, base: sampling.Pose, upper: NDArray[np.bool_],
    at_least_s: float,
) -> float:  # fmt: skip
    """How long the upper body's offset fades: its largest joint gap (relative to the
    upper body's root, so the root's own offset, which fades with the legs, is not
    counted) at ``ARMS_M_S``, within ``at_least_s`` and ``MAX_ARMS_S``."""
    ix = pose_kernels.leg_index(skel)  # the compiled forward kinematics: it runs on a tick
    a = pose_kernels.forward(ix.parents, ix.offsets_m, *_contiguous(start))[1][upper]
    b = pose_kernels.forward(ix.parents, ix.offsets_m, *_contiguous(base))[1][upper]
    gap_m = float(np.linalg.norm((a - a[0]) - (b - b[0]), axis=-1).max(initial=0.0))
    return min(max(at_least_s, gap_m / ARMS_M_S), max(MAX_ARMS_S, at_least_s))


def _contiguous(pose: sampling.Pose) -> sampling.Pose:
    return (np.ascontiguousarray(pose[0], dtype=np.float64),
            np.ascontiguousarray(pose[1], dtype=np.float64))  # fmt: skip


def offset(
    pose: sampling.Pose, start: sampling.Pose, base: sampling.Pose, w: float, w_arms: float,
    upper: NDArray[np.bool_],
) -> sampling.Pose:  # fmt: skip
    """``pose`` plus the offset of ``start`` from ``base``, that offset faded by ``w`` (0:
    all of it, 1: none), by ``w_arms`` for the ``upper`` joints: root added, rotations
    pre-multiplied per joint."""
    delta = quat.mul(start[1], quat.inv(base[1]))
    ident = quat.identity(delta.shape[:-1])
    eased = sampling.slerp_pose(delta, ident, w)
    if w_arms != w:
        eased[upper] = sampling.slerp_pose(delta[upper], ident[upper], w_arms)
    lrot = quat.mul(eased, pose[1])
    return pose[0] + (1.0 - w) * (start[0] - base[0]), quat.normalize(lrot)
