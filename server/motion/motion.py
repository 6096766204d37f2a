"""A motion: per-frame local joint rotations and translations on one skeleton."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion.skeleton import Skeleton


@dataclass(frozen=True, eq=False)
class Motion:
    """Frames of local joint transforms.

    Attributes:
        skeleton: the hierarchy, J joints.
        lrot: ``(F, J, 4)`` local rotations, quaternions x,y,z,w (the root's is in the world).
        lpos_m: ``(F, J, 3)`` local translations in metres: the rest offset, or the
            joint's position channels where it has them (the root's is its world position).
        frame_time_s: seconds between frames.
    """

    skeleton: Skeleton
    lrot: NDArray[np.float64]
    lpos_m: NDArray[np.float64]
    frame_time_s: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "lrot", np.asarray(self.lrot, dtype=np.float64))
        object.__setattr__(self, "lpos_m", np.asarray(self.lpos_m, dtype=np.float64))
        j = self.skeleton.n_joints
        if self.lrot.ndim != 3 or self.lrot.shape[1:] != (j, 4):
            raise ValueError(f"lrot has shape {self.lrot.shape}, expected (F, {j}, 4)")
        if self.lpos_m.shape != (*self.lrot.shape[:2], 3):
            raise ValueError(f"lpos_m has shape {self.lpos_m.shape}, expected (F, {j}, 3)")
        if not self.frame_time_s > 0.0:
            raise ValueError(f"frame_time_s must be positive, got {self.frame_time_s}")

    @classmethod
    def from_root(
        cls,
        skeleton: Skeleton,
        root_pos_m: NDArray[np.float64],
        lrot: NDArray[np.float64],
        frame_time_s: float,
    ) -> Motion:
        """A motion whose only translated joint is the root (``root_pos_m``: ``(F, 3)``)."""
        lpos = np.broadcast_to(skeleton.offsets_m, (len(root_pos_m), skeleton.n_joints, 3)).copy()
        lpos[:, 0] = root_pos_m
        return cls(skeleton, lrot, lpos, frame_time_s)

    @property
    def n_frames(self) -> int:
        return int(self.lrot.shape[0])

    @property
    def duration_s(self) -> float:
        return self.n_frames * self.frame_time_s

    @property
    def root_pos_m(self) -> NDArray[np.float64]:
        """``(F, 3)`` root position in the world, metres."""
        return self.lpos_m[:, 0]

    def frames(self, start: int, stop: int | None = None) -> Motion:
        """The frames ``[start, stop)`` as a new motion."""
        return Motion(
            self.skeleton, self.lrot[start:stop], self.lpos_m[start:stop], self.frame_time_s
        )
