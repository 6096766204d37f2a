"""A block raised while the legs keep stepping: the defence clip's upper body, layered.

A fighter caught in a step cannot stop its feet (they are planted by the step's footing)
but can still get an arm up, as a boxer covers while moving in. ``UpperLayer`` takes the
joints from the spine up (trunk, neck, head, both arms) from a block clip, in their local
rotations, over whatever the legs play (a step, then the guard it ends in), faded in over
``FADE_IN_S`` and out over the clip's last ``FADE_OUT_S``. The hips, the legs and the
root are the step's own, so the feet stay where the footing has them. Evasions (slips,
the duck) move the hips and are not layered. Pure: poses in, poses out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import quat, sampling
from sparring.server.motion.motion import Motion
from sparring.server.motion.skeleton import Skeleton

FADE_IN_S = 0.05  # as a defence from the guard (fighter.DEFENCE_FADE_S)
FADE_OUT_S = 0.15
UPPER_ROOT = "Spine"


def upper_body(skel: Skeleton, root: str = UPPER_ROOT) -> NDArray[np.bool_]:
    """``(J,)`` True for ``root`` and every joint below it."""
    return skel.subtree(skel.index(root))


@dataclass(frozen=True, eq=False)
class UpperLayer:
    """``motion``'s upper body (``mask`` ``(J,)``) over the pose below, from ``start_s``."""

    motion: Motion
    start_s: float
    mask: NDArray[np.bool_]

    def __post_init__(self) -> None:
        if self.mask.shape != (self.motion.lrot.shape[1],):
            raise ValueError(f"mask of shape {self.mask.shape} for {self.motion.lrot.shape[1]}")

    @property
    def end_s(self) -> float:
        return self.start_s + self.motion.duration_s

    def weight(self, now_s: float) -> float:
        """0 before the start and after the end, 1 between the fades (smoothstep)."""
        t = now_s - self.start_s
        rise = sampling.smoothstep(t / FADE_IN_S)
        fall = sampling.smoothstep((self.motion.duration_s - t) / FADE_OUT_S)
        return float(min(rise, fall)) if 0.0 <= t <= self.motion.duration_s else 0.0

    def apply(self, pose: sampling.Pose, now_s: float) -> sampling.Pose:
        """``pose`` (root ``(3,)``, local rotations ``(J, 4)``) with the layer's upper body."""
        w = self.weight(now_s)
        if w <= 0.0:
            return pose
        _, clip_lrot = sampling.at_time(self.motion, now_s - self.start_s)
        lrot = pose[1].copy()
        m = self.mask
        lrot[m] = quat.slerp(lrot[m], clip_lrot[m], np.full(int(m.sum()), w))
        return pose[0], lrot
