"""A block's arm on the strike's path: the fitted fist offset, faded in and out.

The defence clip brings the forearm up; ``Cover`` adds the offset ``defence.choose`` found
(world metres) to the blocking fist, by two-bone IK on the arm after the feet are placed.
Its weight rises with a smoothstep from the clip's start to its cover frame, holds while
the clip holds the block, and falls back to 0 by the clip's end, so the arm never jumps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import arms, sampling
from sparring.server.motion.skeleton import Skeleton

HOLD_FRACTION = 0.5  # the block is held until this fraction of the clip, then released


@dataclass(frozen=True, eq=False)
class Cover:
    """From ``start_s``: ``fist`` (None: an evasion) moved by ``offset_m`` ``(3,)`` world m,
    fully at ``cover_s`` after the start, released by ``end_s``."""

    start_s: float
    fist: str | None
    offset_m: NDArray[np.float64]
    cover_s: float
    end_s: float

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
        return root, arms.shift_fist(skel, root, lrot, self.fist, w * np.asarray(self.offset_m))
