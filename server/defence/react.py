"""The fighter flinches when hit: the upper body gives way along the blow, then recovers.

Procedural and additive, applied to the pose shown after the feet are placed: the spine,
neck and head turn about the horizontal axis across the blow (``up x direction``), each
taking a share of ``FLINCH_RAD`` (a head hit bends the neck and head most, a trunk hit
the spine), rising in ``RISE_S`` and recovering over ``RECOVER_S`` with smooth ends, so
nothing pops: a blow to the head moves it about 10 cm in 70 ms (peak 2.4 m/s).
The feet and legs are untouched, so planted feet stay planted.

Quaternions x, y, z, w; ``lrot`` local rotations, the root's in the world frame.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import quat
from sparring.server.motion.sampling import smoothstep

FLINCH_RAD = np.radians(24.0)
RISE_S = 0.07
RECOVER_S = 0.4
CHAIN = ("Spine", "Spine1", "Spine2", "Neck", "Head")
SHARES = {
    "head": (0.1, 0.15, 0.25, 0.3, 0.2),
    "trunk": (0.35, 0.3, 0.2, 0.1, 0.05),
}


def envelope(t_s: float) -> float:
    """0..1..0: the flinch's strength ``t_s`` after the hit (0 before and after)."""
    if t_s <= 0.0 or t_s >= RISE_S + RECOVER_S:
        return 0.0
    if t_s < RISE_S:
        return float(smoothstep(t_s / RISE_S))
    return float(1.0 - smoothstep((t_s - RISE_S) / RECOVER_S))


def flinch(
    names: tuple[str, ...],
    lrot: NDArray[np.float64],
    direction_m: NDArray[np.float64],
    zone: str,
    t_s: float,
) -> NDArray[np.float64]:
    """``(J, 4)`` local rotations with the flinch ``t_s`` after a hit pushing along
    ``direction_m`` ``(3,)`` (world; its horizontal part is used) on ``zone``."""
    strength = envelope(t_s)
    push = np.array([direction_m[0], 0.0, direction_m[2]])
    norm = float(np.linalg.norm(push))
    if strength == 0.0 or norm < 1e-9:
        return lrot
    axis_world = quat.cross([0.0, 1.0, 0.0], push / norm)
    axis = quat.apply(quat.inv(lrot[0]), axis_world)  # the hips' frame, as the spine's
    out = lrot.copy()
    for joint, share in zip(CHAIN, SHARES.get(zone, SHARES["trunk"]), strict=True):
        if joint in names:
            j = names.index(joint)
            turn = quat.from_axis_angle(axis, share * strength * FLINCH_RAD)
            out[j] = quat.mul(turn, lrot[j])
    return out
