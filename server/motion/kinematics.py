"""Forward kinematics, vectorised over frames (and any other leading axes).

The sweep goes one depth level of the tree at a time (about 8 levels for a human),
each level a single numpy operation over all its joints and all frames, so the cost
does not grow with a Python loop over joints.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import quat
from sparring.server.motion.motion import Motion
from sparring.server.motion.skeleton import Skeleton


def forward(
    skeleton: Skeleton, lrot: NDArray[np.float64], lpos_m: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Global rotations and positions from local ones.

    Args:
        skeleton: J joints, parents first.
        lrot: ``(..., J, 4)`` local quaternions x,y,z,w.
        lpos_m: ``(..., J, 3)`` local translations, metres.

    Returns:
        ``(grot, gpos_m)``: ``(..., J, 4)`` world rotations and ``(..., J, 3)`` world
        positions in metres.
    """
    lrot = np.asarray(lrot, dtype=np.float64)
    lpos_m = np.asarray(lpos_m, dtype=np.float64)
    grot = np.empty(np.broadcast_shapes((*lrot.shape[:-1], 4), (*lpos_m.shape[:-1], 4)))
    gpos = np.empty((*grot.shape[:-1], 3))
    lrot = np.broadcast_to(lrot, grot.shape)
    lpos_m = np.broadcast_to(lpos_m, gpos.shape)
    grot[..., 0, :] = lrot[..., 0, :]
    gpos[..., 0, :] = lpos_m[..., 0, :]
    for level in skeleton.levels[1:]:
        par = skeleton.parents[level]
        pr = grot[..., par, :]
        grot[..., level, :] = quat.mul(pr, lrot[..., level, :])
        gpos[..., level, :] = gpos[..., par, :] + quat.apply(pr, lpos_m[..., level, :])
    return grot, gpos


def pose_lpos(skeleton: Skeleton, root_m: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(J, 3)`` a single pose's local translations: the bone offsets, the root at
    ``root_m`` ``(3,)`` (metres)."""
    lpos = skeleton.offsets_m.copy()
    lpos[0] = root_m
    return lpos


def pose_positions(
    skeleton: Skeleton, root_m: NDArray[np.float64], lrot: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``(J, 3)`` world joint positions of one pose: root ``(3,)`` m, ``lrot`` ``(J, 4)``."""
    return forward(skeleton, lrot, pose_lpos(skeleton, root_m))[1]


def positions(motion: Motion) -> NDArray[np.float64]:
    """``(F, J, 3)`` world joint positions of a motion, metres."""
    return forward(motion.skeleton, motion.lrot, motion.lpos_m)[1]


def end_site_positions(
    skeleton: Skeleton, grot: NDArray[np.float64], gpos_m: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``(..., E, 3)`` world positions of the End Sites, given FK output."""
    par = skeleton.end_parents
    return gpos_m[..., par, :] + quat.apply(grot[..., par, :], skeleton.end_offsets_m)


def rest_positions(skeleton: Skeleton) -> NDArray[np.float64]:
    """``(J, 3)`` world joint positions with every rotation at identity."""
    return forward(skeleton, quat.identity((skeleton.n_joints,)), skeleton.offsets_m)[1]


def to_local(skeleton: Skeleton, grot: NDArray[np.float64]) -> NDArray[np.float64]:
    """Local rotations ``(..., J, 4)`` from world rotations (the inverse of the sweep)."""
    lrot = np.array(grot, dtype=np.float64, copy=True)
    par = skeleton.parents[1:]
    lrot[..., 1:, :] = quat.mul(quat.inv(grot[..., par, :]), grot[..., 1:, :])
    return lrot
