"""Synthetic humanoid motions for the adaptation tests (no library needed)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sparring.server.adapt import body as bd
from sparring.server.motion import kinematics, quat
from sparring.server.motion.skeleton import Skeleton

Array = NDArray[np.float64]


def wobble(
    skel: Skeleton, n_frames: int, seed: int, spread_rad: float = 0.3
) -> tuple[Array, Array]:
    """Local rotations/translations: random smooth-ish poses, elbows and knees bent
    (a straight limb is clamped by the decoder, so it would not round-trip exactly)."""
    rng = np.random.default_rng(seed)
    lrot = quat.from_euler("ZXY", rng.normal(0.0, spread_rad, (n_frames, bd.J, 3)))
    # ZXY angles: arms (bones along X) bend about Y, legs (bones along Y) about X.
    bends = ([0.0, 0.0, -0.8], [0.0, 0.0, 0.8], [0.0, 0.8, 0.0], [0.0, 0.8, 0.0])
    for j, bend in zip(bd.LIMB_MID, bends, strict=True):
        lrot[:, j] = quat.mul(lrot[:, j], quat.from_euler("ZXY", np.tile(bend, (n_frames, 1))))
    lpos = np.broadcast_to(skel.offsets_m, (n_frames, bd.J, 3)).copy()
    lpos[:, 0] += rng.normal(0.0, 0.05, (n_frames, 3))
    return lrot, lpos


def stance(skel: Skeleton, n_frames: int) -> tuple[Array, Array]:
    """A still, slightly crouched stance with both balls of the feet on the floor."""
    lrot = quat.identity((n_frames, bd.J))
    knee = quat.from_euler("ZXY", [0.0, 0.35, 0.0])
    hip = quat.from_euler("ZXY", [0.0, -0.2, 0.0])
    ankle = quat.from_euler("ZXY", [0.0, -0.15, 0.0])
    for name_set, q in (((16, 21), hip), ((17, 22), knee), ((18, 23), ankle)):
        lrot[:, list(name_set)] = q
    lrot[:, 8] = quat.from_euler("ZXY", [0.0, 0.0, -1.2])
    lrot[:, 13] = quat.from_euler("ZXY", [0.0, 0.0, 1.2])
    lrot[:, 7] = quat.from_euler("ZXY", [-1.2, 0.0, 0.0])
    lrot[:, 12] = quat.from_euler("ZXY", [1.2, 0.0, 0.0])
    lpos = np.broadcast_to(skel.offsets_m, (n_frames, bd.J, 3)).copy()
    _, gpos = kinematics.forward(skel, lrot, lpos)
    lpos[:, 0, 1] -= gpos[:, bd.TOE_BASES, 1].min() - 0.025
    return lrot, lpos
