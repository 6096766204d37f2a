"""Which joints the quality figures look at, and how tall the body stands.

The figures need a pelvis, the points of each foot that touch the floor (ankle for the
heel, ball of the foot), the hinges that must not flip (knees, elbows) and a leg to
measure sizes with. ``from_joint_map`` takes them from any rig a joint map fits; a test
skeleton of three joints names them itself.

Standing pelvis height (the 1.0 of the pelvis ratio): the pelvis above the floor with
the body upright on straight legs. When the rest pose stands (its ankles hang at least
``UPRIGHT_FRACTION`` of the leg below its hip joints, as in a T-pose) it is the rest
pelvis height above the rest pose's lowest foot joint, plus ``FOOT_CLEARANCE_M`` (foot
joints sit above the sole). Rigs whose rest pose lies along an axis (Bandai's) use the
straight legs instead: leg length + the pelvis's median height above its hip joints +
the ankle's lowest height, both over the clip.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import humanoid, kinematics
from sparring.server.motion.joint_map import SIDES, JointMap
from sparring.server.motion.skeleton import Skeleton

Array = NDArray[np.float64]
Index = NDArray[np.int64]
#: A foot joint standing on the floor is this high above it (the sole is at 0).
FOOT_CLEARANCE_M = humanoid.TOE_BASE_HEIGHT_M
#: The rest pose stands if its legs hang at least this fraction of their length down.
UPRIGHT_FRACTION = 0.9


@dataclass(frozen=True, eq=False)
class Roles:
    """Joint indices of one skeleton for the quality figures.

    Attributes:
        pelvis: the pelvis joint.
        feet: ``(N, K)`` per foot, its floor points (ankle, ball of the foot).
        hinges: ``(H, 3)`` root, middle, end of each knee or elbow.
        hinge_names: ``(H,)`` names for reports (``"knee_left"``...).
        legs: ``(L, 3)`` hip, knee, ankle of each leg (sizes and standing height).
    """

    pelvis: int
    feet: Index
    hinges: Index
    hinge_names: tuple[str, ...]
    legs: Index

    def __post_init__(self) -> None:
        object.__setattr__(self, "feet", np.atleast_2d(np.asarray(self.feet, dtype=np.int64)))
        object.__setattr__(self, "hinges", np.asarray(self.hinges, dtype=np.int64).reshape(-1, 3))
        object.__setattr__(self, "legs", np.asarray(self.legs, dtype=np.int64).reshape(-1, 3))
        if len(self.hinge_names) != self.hinges.shape[0]:
            n = self.hinges.shape[0]
            raise ValueError(f"{len(self.hinge_names)} hinge names for {n} hinges")
        if self.legs.shape[0] == 0:
            raise ValueError("roles need at least one leg (hip, knee, ankle)")


def from_joint_map(jm: JointMap) -> Roles:
    """The roles of a rig bound by a joint map: both feet, knees and elbows, both legs."""
    feet = np.stack([jm.indices([f"ankle_{s}", f"toe_{s}"]) for s in SIDES])
    legs = np.stack([jm.indices([f"hip_{s}", f"knee_{s}", f"ankle_{s}"]) for s in SIDES])
    arms = np.stack([jm.indices([f"shoulder_{s}", f"elbow_{s}", f"wrist_{s}"]) for s in SIDES])
    names = tuple(f"{k}_{s}" for k in ("knee", "elbow") for s in SIDES)
    return Roles(jm["hips"], feet, np.concatenate((legs, arms)), names, legs)


def leg_length_m(skeleton: Skeleton, roles: Roles) -> float:
    """Mean hip -> knee -> ankle bone length of the legs, metres (from the offsets)."""
    bone = np.linalg.norm(skeleton.offsets_m, axis=-1)
    return float(bone[roles.legs[:, 1:]].sum(axis=-1).mean())


def _rest_stands(rest: Array, roles: Roles, leg_m: float) -> bool:
    drop = rest[roles.legs[:, 0], 1] - rest[roles.legs[:, 2], 1]
    return bool(np.all(drop >= UPRIGHT_FRACTION * leg_m))


def standing_pelvis_m(skeleton: Skeleton, roles: Roles, gpos_m: Array) -> float:
    """The standing pelvis height of the module docstring, metres; ``gpos_m`` ``(F, J, 3)``
    is the clip (used only when the rest pose does not stand)."""
    rest = kinematics.rest_positions(skeleton)
    leg = leg_length_m(skeleton, roles)
    if _rest_stands(rest, roles, leg):
        lowest = rest[roles.feet.ravel(), 1].min()
        return float(rest[roles.pelvis, 1] - lowest + FOOT_CLEARANCE_M)
    hips = gpos_m[:, roles.legs[:, 0], 1].mean(axis=-1)
    above = np.median(gpos_m[:, roles.pelvis, 1] - hips)
    ankle = max(float(gpos_m[:, roles.legs[:, 2], 1].min()), 0.0)
    return float(leg + above + ankle)


def standing_feet_m(skeleton: Skeleton, roles: Roles, gpos_m: Array) -> Array:
    """``(N, K)`` each foot point's height standing on the floor, metres: its rest height
    above the rest pose's lowest foot joint plus ``FOOT_CLEARANCE_M`` when the rest
    pose stands, else its lowest height over the clip."""
    rest = kinematics.rest_positions(skeleton)
    if _rest_stands(rest, roles, leg_length_m(skeleton, roles)):
        y = rest[roles.feet, 1]
        return np.asarray(y - y.min() + FOOT_CLEARANCE_M)
    return np.asarray(gpos_m[:, roles.feet, 1].min(axis=0))
