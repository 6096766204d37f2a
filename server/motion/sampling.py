"""Poses at any time: interpolation between frames, looping, and cross-fades.

A pose here is ``(root_pos_m (..., 3), lrot (..., J, 4))``: the root's world position
and every joint's local rotation (the root's is its world rotation), as the stream
carries it. Non-root joints keep their rest offsets.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import pose_kernels, quat
from sparring.server.motion.motion import Motion

Pose = tuple[NDArray[np.float64], NDArray[np.float64]]


def at_frame(motion: Motion, frame: float) -> Pose:
    """The pose at fractional ``frame`` (clamped to the clip), interpolated linearly/slerp."""
    f = min(max(float(frame), 0.0), float(motion.n_frames - 1))
    i = min(int(f), motion.n_frames - 2) if motion.n_frames > 1 else 0
    a = f - i
    if motion.n_frames == 1 or a == 0.0:
        return motion.root_pos_m[i].copy(), motion.lrot[i].copy()
    root = (1.0 - a) * motion.root_pos_m[i] + a * motion.root_pos_m[i + 1]
    return root, slerp_pose(motion.lrot[i], motion.lrot[i + 1], a)


def at_time(motion: Motion, t_s: float, *, loop: bool = False) -> Pose:
    """The pose ``t_s`` seconds into the clip; a looping clip wraps (its last frame = its first)."""
    frame = t_s / motion.frame_time_s
    if loop and motion.n_frames > 1:
        frame = float(np.mod(frame, motion.n_frames - 1))
    return at_frame(motion, frame)


def smoothstep(x: NDArray[np.float64] | float) -> NDArray[np.float64]:
    """0 to 1 with zero slope at both ends (C1), for blend weights."""
    # ufuncs, not np.clip: its Python-level dispatch costs more than the ramp on a scalar
    x = np.minimum(np.maximum(np.asarray(x, dtype=np.float64), 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def blend(a: Pose, b: Pose, weight_b: float) -> Pose:
    """``a`` cross-faded towards ``b`` by ``weight_b`` in [0, 1] (per joint slerp)."""
    w = min(max(float(weight_b), 0.0), 1.0)
    root = (1.0 - w) * a[0] + w * b[0]
    return root, slerp_pose(a[1], b[1], w)


def slerp_pose(a: NDArray[np.float64], b: NDArray[np.float64], t: float) -> NDArray[np.float64]:
    """``quat.slerp(a, b, t)`` for one pose's ``(J, 4)`` rotations (compiled: every fighter
    samples its clip every tick), any other shape by ``quat.slerp``."""
    if a.ndim == 2 and a.shape == b.shape:
        return pose_kernels.slerp_rows(
            np.ascontiguousarray(a, dtype=np.float64), np.ascontiguousarray(b, dtype=np.float64), t
        )
    return quat.slerp(a, b, np.full(np.broadcast_shapes(a.shape, b.shape)[:-1], t))
