"""A batch of bodies on the humanoid topology: bone lengths, and the joint groups
the adaptation sweeps over.

Every character (and the library actor) shares ``sparring.server.motion.humanoid``'s
hierarchy and rest directions; only bone lengths differ. A ``Body`` holds those
lengths for any number of characters at once (leading axes), so one decode call
serves a whole crowd. The index constants below name the limb groups the decoder
and the solver work on, in the paper's order (left arm, right arm, left leg,
right leg), so no code loops over joints by name.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import humanoid
from sparring.server.motion.skeleton import Skeleton

Array = NDArray[np.float64]
J = len(humanoid.JOINTS)


def _ix(*names: str) -> NDArray[np.int64]:
    return np.array([humanoid.JOINTS.index(n) for n in names], dtype=np.int64)


#: Spine chain Hips -> Neck (the spline's control points on our topology).
SPINE = _ix("Hips", "Spine", "Spine1", "Spine2", "Neck")
#: Limbs in the paper's order la, ra, ll, rl: root (shoulder/hip), middle, end.
LIMB_ROOT = _ix("LeftArm", "RightArm", "LeftUpLeg", "RightUpLeg")
LIMB_MID = _ix("LeftForeArm", "RightForeArm", "LeftLeg", "RightLeg")
LIMB_END = _ix("LeftHand", "RightHand", "LeftFoot", "RightFoot")
#: The joint whose frame holds each limb's l_i (the limb root's parent).
LIMB_FRAME = _ix("LeftShoulder", "RightShoulder", "Hips", "Hips")
#: Rigid groups placed from their parent's rotation, in sweep order.
RIGID_UPPER = _ix("Head", "LeftShoulder", "RightShoulder")
RIGID_ROOTS = _ix("LeftArm", "RightArm", "LeftUpLeg", "RightUpLeg")
FISTS = _ix("LeftFist", "RightFist")
TOE_BASES = _ix("LeftToeBase", "RightToeBase")
TOE_TIPS = _ix("LeftToeTip", "RightToeTip")
FEET = _ix("LeftFoot", "RightFoot")
#: Swivel reference a_i in the limb frame: outward. Its singular axis (a limb
#: pointing straight sideways) is only met by straight limbs, where alpha is moot.
SWIVEL_REF = np.array([[1.0, 0, 0], [-1.0, 0, 0], [1.0, 0, 0], [-1.0, 0, 0]])


@cache
def reference_skeleton() -> Skeleton:
    # Rest directions do not depend on lengths: any valid segment set will do.
    return humanoid.build_skeleton({s: 0.1 for s in (*humanoid.SEGMENTS, "head")})


@cache
def parents() -> NDArray[np.int64]:
    """``(J,)`` parent index of each humanoid joint."""
    return reference_skeleton().parents


@cache
def rest_dirs() -> Array:
    """``(J, 3)`` unit rest direction of each bone in its parent's frame (root: 0);
    read-only (cached)."""
    off = reference_skeleton().offsets_m.copy()
    off[0] = 0.0
    n = np.linalg.norm(off, axis=1, keepdims=True)
    dirs = np.divide(off, n, out=np.zeros_like(off), where=n > 0)
    dirs.flags.writeable = False
    return dirs


@dataclass(frozen=True, eq=False)
class Body:
    """Bone lengths of one or many characters.

    Attributes:
        bone_m: ``(..., J)`` length of the bone ending at each joint, metres
            (0 for the root), leading axes = characters.
        hips_rest_m: ``(...)`` rest height of the Hips joint (for reports only).
    """

    bone_m: Array
    hips_rest_m: Array

    def __post_init__(self) -> None:
        object.__setattr__(self, "bone_m", np.asarray(self.bone_m, dtype=np.float64))
        object.__setattr__(self, "hips_rest_m", np.asarray(self.hips_rest_m, dtype=np.float64))
        if self.bone_m.shape[-1:] != (J,):
            raise ValueError(f"bone_m has shape {self.bone_m.shape}, expected (..., {J})")
        if self.hips_rest_m.shape != self.bone_m.shape[:-1]:
            raise ValueError("hips_rest_m must have the leading shape of bone_m")
        if not np.all(np.isfinite(self.bone_m)) or np.any(self.bone_m[..., 1:] <= 0.0):
            raise ValueError("bone lengths must be finite and positive")

    @property
    def shape(self) -> tuple[int, ...]:
        return self.bone_m.shape[:-1]

    def limb_m(self) -> tuple[Array, Array]:
        """``(..., 4)`` proximal and distal segment lengths of la, ra, ll, rl."""
        return self.bone_m[..., LIMB_MID], self.bone_m[..., LIMB_END]

    def leg_m(self) -> Array:
        """``(...)`` leg length (thigh + shin): the root's normalising size."""
        return self.bone_m[..., LIMB_MID[2]] + self.bone_m[..., LIMB_END[2]]

    def spine_m(self) -> Array:
        """``(..., 4)`` lengths of the spine bones Hips -> Neck."""
        return self.bone_m[..., SPINE[1:]]

    def offsets_m(self) -> Array:
        """``(..., J, 3)`` rest offsets (root: its rest position above the origin)."""
        off = rest_dirs() * self.bone_m[..., None]
        off[..., 0, 1] = self.hips_rest_m
        return off

    def per_character(self, n_axes: int = 1) -> Body:
        """The same bodies with ``n_axes`` unit axes appended (to broadcast over frames)."""
        ones = (1,) * n_axes
        return Body(
            self.bone_m.reshape(*self.shape, *ones, J), self.hips_rest_m.reshape(*self.shape, *ones)
        )

    def __getitem__(self, key: int | slice) -> Body:
        return Body(self.bone_m[key], self.hips_rest_m[key])


def body_of(skeleton: Skeleton) -> Body:
    """The body of one humanoid skeleton (ValueError if it is another topology)."""
    if skeleton.names != humanoid.JOINTS:
        raise ValueError("adaptation needs the humanoid topology (sparring.server.motion.humanoid)")
    bone = np.linalg.norm(skeleton.offsets_m, axis=1)
    bone[0] = 0.0
    return Body(bone, np.asarray(skeleton.offsets_m[0, 1]))


def stack(skeletons: Sequence[Skeleton]) -> Body:
    """One ``Body`` of shape ``(C,)`` for ``C`` humanoid skeletons."""
    bodies = [body_of(s) for s in skeletons]
    return Body(np.stack([b.bone_m for b in bodies]), np.array([b.hips_rest_m for b in bodies]))
