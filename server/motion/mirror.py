"""Left/right mirroring of a motion across the fighter's sagittal plane, any skeleton.

The plane is vertical, contains the fighter's facing (yaw ``facing_rad``, forward
``(sin, 0, cos)``) and passes through ``centre_xz``. A right kick mirrored there is the
same kick thrown with the left leg: every joint's world position is reflected and the
joints trade sides (``LeftFoot`` moves where ``RightFoot`` was, reflected).

Reflecting positions in a plane of yaw theta is reflecting in the world's X = 0 plane
(``M_x``) and then turning by 2 theta. So the mirrored motion keeps the hierarchy and
reflects everything in its own X = 0 plane: rest offsets and local translations
``x -> -x``, local rotations conjugated by ``M_x`` (``(x, y, z, w) -> (x, -y, -z, w)``),
each joint taking its side partner's values; the root alone gets the 2 theta turn and
the shift that puts the plane through ``centre_xz``. Forward kinematics then gives
exactly the reflected positions, whatever the rest pose, and mirroring twice with the
same plane is the identity.

Side partners come from the joint map's left/right roles (and the chains between them
and the centre), then name patterns (``Left``/``Right``, ``_L``/``_R``, ``lThigh``...)
and child order below them, so fingers, twist bones and eyes follow.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import joint_map, quat
from sparring.server.motion.joint_map import LIMB_ROLES, JointMap
from sparring.server.motion.motion import Motion
from sparring.server.motion.skeleton import Skeleton

Array = NDArray[np.float64]
#: How a point (a polar vector) and a rotation axis (an axial vector) reflect in X = 0.
POLAR = np.array([-1.0, 1.0, 1.0])
AXIAL = np.array([1.0, -1.0, -1.0])
_SWAP_WORD = re.compile(r"Left|Right|left|right")
_SWAP_LETTER = re.compile(r"(?<![A-Za-z])[LR](?![a-z])")
_SWAP_PREFIX = re.compile(r"^[lr](?=[A-Z])")
_OTHER = {"Left": "Right", "Right": "Left", "left": "right", "right": "left",
          "L": "R", "R": "L", "l": "r", "r": "l"}  # fmt: skip


class MirrorError(ValueError):
    """A skeleton whose left and right sides cannot be paired."""


@dataclass(frozen=True)
class Plane:
    """The mirror plane: vertical, along ``facing_rad`` (yaw about +Y), through
    ``centre_xz`` (world x, z metres)."""

    facing_rad: float
    centre_xz: tuple[float, float]

    def __post_init__(self) -> None:
        if not np.all(np.isfinite([self.facing_rad, *self.centre_xz])):
            raise ValueError(f"mirror plane must be finite, got {self}")


def reflect_quat(q: Array) -> Array:
    """Rotations ``(..., 4)`` conjugated by the X = 0 reflection: ``(x, -y, -z, w)``."""
    return np.asarray(q) * np.array([1.0, -1.0, -1.0, 1.0])


def swap_side_name(name: str) -> str:
    """The other side's name: ``LeftArm`` <-> ``RightArm``, ``Hand_L`` <-> ``Hand_R``,
    ``CC_Base_L_Thigh``, ``LHipJoint``, ``lThigh``...; a name with no side as is."""
    for pattern in (_SWAP_WORD, _SWAP_LETTER, _SWAP_PREFIX):
        if pattern.search(name):
            return pattern.sub(lambda m: _OTHER[m.group(0)], name)
    return name


class _Pairing:
    """The side permutation under construction (-1: not yet paired)."""

    def __init__(self, skeleton: Skeleton) -> None:
        self.skel = skeleton
        self.sigma = np.full(skeleton.n_joints, -1, dtype=np.int64)
        self.sigma[0] = 0

    def pair(self, a: int, b: int) -> None:
        if self.sigma[a] not in (-1, b) or self.sigma[b] not in (-1, a):
            names = self.skel.names
            raise MirrorError(f"{names[a]} and {names[b]}: already paired otherwise")
        self.sigma[a], self.sigma[b] = b, a

    def roles(self, jm: JointMap) -> None:
        """Each left role with its right one, and their ancestors up to where they meet."""
        for role in LIMB_ROLES:
            a, b = jm[f"{role}_left"], jm[f"{role}_right"]
            while a != b:
                self.pair(a, b)
                a, b = int(self.skel.parents[a]), int(self.skel.parents[b])

    def _free(self, parent: int) -> list[int]:
        return [int(c) for c in self.skel.children(parent) if self.sigma[c] < 0]

    def _by_name(self, mine: list[int], theirs: list[int]) -> None:
        names = self.skel.names
        for c in mine:
            match = [d for d in theirs if d != c and names[d] == swap_side_name(names[c])]
            if match and self.sigma[c] < 0 and self.sigma[match[0]] < 0:
                self.pair(c, match[0])

    def children(self, j: int) -> None:
        """Pair the children of ``j`` with those of its partner (by name, then in order)."""
        k = int(self.sigma[j])
        if k == j:
            self._by_name(self._free(j), self._free(j))
            for c in self._free(j):
                self.sigma[c] = c
            return
        if k < j:
            return  # done from the partner
        self._by_name(self._free(j), self._free(k))
        mine, theirs = self._free(j), self._free(k)
        if len(mine) != len(theirs):
            names = self.skel.names
            raise MirrorError(f"{names[j]} and {names[k]} have different children")
        for a, b in zip(mine, theirs, strict=True):
            self.pair(a, b)


def side_permutation(skeleton: Skeleton, jm: JointMap | None = None) -> NDArray[np.int64]:
    """``(J,)`` each joint's side partner (itself for the centre line), MirrorError if
    the two sides differ in shape."""
    jm = joint_map.detect(skeleton) if jm is None else jm
    p = _Pairing(skeleton)
    p.roles(jm)
    for j in range(skeleton.n_joints):
        p.children(j)
    sigma, parents = p.sigma, skeleton.parents
    if np.any(sigma[sigma] != np.arange(len(sigma))) or np.any(
        parents[sigma[1:]] != sigma[parents[1:]]
    ):
        raise MirrorError("the left and right sides of this skeleton do not match")
    return sigma


def partner_names(skeleton: Skeleton, jm: JointMap | None = None) -> dict[str, str]:
    """Joint name -> its side partner's name."""
    sigma = side_permutation(skeleton, jm)
    return {n: skeleton.names[int(s)] for n, s in zip(skeleton.names, sigma, strict=True)}


def mirrored_skeleton(skeleton: Skeleton, sigma: NDArray[np.int64]) -> Skeleton:
    """The hierarchy with each joint's rest offset taken from its partner, reflected."""
    return Skeleton(
        skeleton.names,
        skeleton.parents,
        skeleton.offsets_m[sigma] * POLAR,
        skeleton.channels,
        sigma[skeleton.end_parents],
        skeleton.end_offsets_m * POLAR,
    )


def mirror(motion: Motion, plane: Plane, jm: JointMap | None = None) -> Motion:
    """``motion`` reflected in ``plane``, left and right joints exchanged (module docstring)."""
    sigma = side_permutation(motion.skeleton, jm)
    lrot = reflect_quat(motion.lrot[:, sigma])
    lpos = motion.lpos_m[:, sigma] * POLAR
    turn = quat.yaw_rotation(np.float64(2.0 * plane.facing_rad))
    lrot[:, 0] = quat.mul(turn, lrot[:, 0])
    centre = np.array([plane.centre_xz[0], 0.0, plane.centre_xz[1]])
    lpos[:, 0] = centre + quat.apply(turn, (motion.lpos_m[:, 0] - centre) * POLAR)
    return Motion(mirrored_skeleton(motion.skeleton, sigma), lrot, lpos, motion.frame_time_s)
