"""Where the fighter wants to be: in striking range of the user's head, facing it.

Pure geometry on the floor plane. The band scales with the character's height
because reach does: a punch lands about 0.35 h in front of the pelvis and a kick
about 0.5 h, so between ``BAND_H`` the fighter can do both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

BAND_H = (0.36, 0.58)  # striking band, as fractions of the character's height
FACE_TOLERANCE_RAD = np.deg2rad(20.0)
START_DISTANCE_M = 2.0  # the paper: the fighter starts 2 m in front of the user


@dataclass(frozen=True)
class StepChoice:
    """The step to take (``None``: stay) and the heading to turn to meanwhile."""

    step: str | None
    yaw_rad: float


def heading_to(from_m: NDArray[np.float64], to_m: NDArray[np.float64]) -> float:
    """Yaw (about +Y, 0 = facing +Z) that faces from one floor point to another."""
    d = np.asarray(to_m, dtype=np.float64) - np.asarray(from_m, dtype=np.float64)
    return float(np.arctan2(d[0], d[2]))


def wrap_rad(a: float) -> float:
    """An angle in (-pi, pi]."""
    return float(np.pi - np.mod(np.pi - a, 2.0 * np.pi))


def band_m(height_m: float) -> tuple[float, float]:
    return BAND_H[0] * height_m, BAND_H[1] * height_m


def choose_step(
    root_m: NDArray[np.float64], yaw_rad: float, head_m: NDArray[np.float64], height_m: float
) -> StepChoice:
    """Which step keeps the head in the striking band and in front.

    ``root_m``, ``head_m``: ``(3,)`` world positions (only x and z are used).
    """
    offset = np.asarray(head_m, dtype=np.float64) - np.asarray(root_m, dtype=np.float64)
    distance = float(np.hypot(offset[0], offset[2]))
    face = heading_to(root_m, head_m)
    turn = wrap_rad(face - yaw_rad)
    near, far = band_m(height_m)
    if distance > far:
        return StepChoice("step-forward", face)
    if distance < near:
        return StepChoice("step-back", face)
    if abs(turn) > FACE_TOLERANCE_RAD:
        # Circle round the user: a step to the side the user went, turning meanwhile.
        return StepChoice("step-left" if turn > 0 else "step-right", face)
    return StepChoice(None, yaw_rad)


def start_pose(head_m: NDArray[np.float64] | None) -> tuple[NDArray[np.float64], float]:
    """The fighter's first place: ``START_DISTANCE_M`` in front of the user, facing them.

    With no head yet, the room's far side facing the centre.
    """
    if head_m is None:
        return np.array([0.0, 0.0, START_DISTANCE_M]), np.pi
    head = np.asarray(head_m, dtype=np.float64)
    centre_dir = -head[[0, 2]]
    n = float(np.linalg.norm(centre_dir))
    d = centre_dir / n if n > 1e-6 else np.array([0.0, 1.0])
    root = np.array([head[0] + START_DISTANCE_M * d[0], 0.0, head[2] + START_DISTANCE_M * d[1]])
    return root, heading_to(root, head)
