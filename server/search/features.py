"""Per-pose search features: root frames and the normalised-posture stand-in for q_r.

The root frame of a pose (CONVENTIONS.md): origin on the floor under the hips, +Z
where the pelvis faces (perpendicular to the right-to-left hip line), +Y up. A pose's
feature cloud is a fixed set of role joints in its own root frame divided by the
body's height, so a posture of any character compares with the actor's poses.

That division is a stand-in for the adaptation issue's morphology-independent
representation (paper [14]); ``normalised_posture`` is the one place to swap it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from server.motion import joint_map, kinematics
from server.motion.skeleton import Skeleton
from server.search.align import inverse_transform

F64 = NDArray[np.float64]

#: The joints of a posture cloud, by canonical role (server/data/joint_maps).
FEATURE_ROLES: tuple[str, ...] = (
    "hips", "chest", "head",
    "elbow_left", "wrist_left", "knee_left", "ankle_left", "toe_left",
    "elbow_right", "wrist_right", "knee_right", "ankle_right", "toe_right",
)  # fmt: skip

#: Kovar weights of the role points (the arms and feet carry the strike).
FEATURE_WEIGHTS = np.array([2.0, 1.0, 1.0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1])

#: Index permutation exchanging left and right roles (for mirrored copies).
MIRROR = np.array(
    [
        FEATURE_ROLES.index(
            r.replace("_left", "_tmp").replace("_right", "_left").replace("_tmp", "_right")
        )
        for r in FEATURE_ROLES
    ]
)


def role_joints(skeleton: Skeleton) -> dict[str, str]:
    """Role -> joint name for this skeleton's convention (JointMapError if none fits)."""
    return dict(joint_map.detect(skeleton).names)


def role_indices(skeleton: Skeleton, roles: dict[str, str]) -> NDArray[np.intp]:
    """``(P,)`` joint indices of ``FEATURE_ROLES``."""
    return np.array([skeleton.index(roles[r]) for r in FEATURE_ROLES])


def root_frames(positions_m: F64, skeleton: Skeleton, roles: dict[str, str]) -> F64:
    """``(..., 3)`` root frame of each pose: yaw_rad, x_m, z_m, from ``(..., J, 3)`` positions."""
    hips = positions_m[..., skeleton.index(roles["hips"]), :]
    left = (
        positions_m[..., skeleton.index(roles["hip_left"]), :]
        - positions_m[..., skeleton.index(roles["hip_right"]), :]
    )
    # forward = left x up, so that +X (left) maps to +Z (forward) as in CONVENTIONS.md
    yaw = np.arctan2(-left[..., 2], left[..., 0])
    return np.stack((yaw, hips[..., 0], hips[..., 2]), axis=-1)


def in_root_frame(points_m: F64, frames: F64) -> F64:
    """Points ``(..., K, 3)`` expressed in the root frames ``(..., 3)``."""
    f = frames[..., None, :]
    return inverse_transform(points_m, f[..., 0], f[..., 1], f[..., 2])


def normalised_posture(role_points_m: F64, frames: F64, height_m: float) -> F64:
    """q_r stand-in: ``(..., P, 3)`` role points in their root frame over the body height."""
    if not height_m > 0:
        raise ValueError(f"height must be positive, got {height_m}")
    return in_root_frame(role_points_m, frames) / height_m


def posture(
    skeleton: Skeleton, lrot: F64, lpos_m: F64, height_m: float, roles: dict[str, str] | None = None
) -> F64:
    """The search posture ``(P, 3)`` of one pose (``lrot`` ``(J, 4)``, ``lpos_m`` ``(J, 3)``)."""
    roles = roles if roles is not None else role_joints(skeleton)
    gpos = kinematics.forward(skeleton, lrot, lpos_m)[1]
    frame = root_frames(gpos, skeleton, roles)
    return normalised_posture(gpos[role_indices(skeleton, roles)], frame, height_m)
