"""A block's arm on the strike's path: the fitted fist offset, faded in and out.

The defence clip brings the forearm up; ``Cover`` adds the offset ``defence.choose`` found
(world metres) to the blocking fist, by two-bone IK on the arm after the feet are placed.
Its weight rises with a smoothstep from the clip's start to its cover frame, holds while
the clip holds the block, and falls back to 0 by the clip's end, so the arm never jumps.
A block raised over a step (``aim_m``) is aimed instead: its forearm's middle goes to a
world point on the strike's path, whatever the step does to the shoulders under it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import arms, kinematics, sampling
from sparring.server.motion.skeleton import Skeleton

HOLD_FRACTION = 0.5  # the block is held until this fraction of the clip, then released


@dataclass(frozen=True, eq=False)
class Cover:
    """From ``start_s``: ``fist`` (None: an evasion) moved by ``offset_m`` ``(3,)`` world m
    (or so that its forearm's middle is at ``aim_m`` ``(3,)`` world m), fully at ``cover_s``
    after the start, released by ``end_s``."""

    start_s: float
    fist: str | None
    offset_m: NDArray[np.float64]
    cover_s: float
    end_s: float
    aim_m: NDArray[np.float64] | None = None

    def weight(self, now_s: float) -> float:
        t = now_s - self.start_s
        hold = max(HOLD_FRACTION * self.end_s, self.cover_s)
        if t < hold:
            return float(sampling.smoothstep(t / max(self.cover_s, 1e-6)))
        return float(1.0 - sampling.smoothstep((t - hold) / max(self.end_s - hold, 1e-6)))

    def apply(
        self, skel: Skeleton, pose: tuple[NDArray[np.float64], NDArray[np.float64]], now_s: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        w = self.weight(now_s)
        if self.fist is None or w <= 0.0:
            return pose
        root, lrot = pose
        offset = self.offset_m if self.aim_m is None else self._to_aim(skel, pose)
        return root, arms.shift_fist(skel, root, lrot, self.fist, w * np.asarray(offset))

    def _to_aim(
        self, skel: Skeleton, pose: tuple[NDArray[np.float64], NDArray[np.float64]]
    ) -> NDArray[np.float64]:
        """``(3,)`` the fist's move that puts the forearm's middle on ``aim_m`` (world m)."""
        assert self.fist is not None and self.aim_m is not None
        gpos = kinematics.pose_positions(skel, pose[0], pose[1])
        _, elbow, fist = arms.arm_joints(skel, self.fist)
        return np.asarray(self.aim_m - 0.5 * (gpos[elbow] + gpos[fist]))
