"""Where the user's fist or foot touches the fighter: capsules on the fighter's pose.

The fighter's body is a few capsules between joints of the pose shown (radii scale with
the character's height; 1.75 m is the library actor): a head sphere above the neck, the
trunk from hips to the top of the spine, upper arms, forearms, thighs and shins. A user's
limb is a sphere (a fist ``LIMB_RADIUS_M``). A touch is the sphere meeting a capsule;
``zone`` says which: "head" and "trunk" are hits, "arm" is a blocked strike, "leg" a hit
on the legs. A sphere meeting an arm is blocked even where it also meets the body (a
guarding forearm lies on the chest or by the face: the blow meets it first).
Pure: joint positions in, touches out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

ACTOR_HEIGHT_M = 1.75
LIMB_RADIUS_M = 0.05
HEAD_RADIUS_M = 0.11
HEAD_ABOVE_NECK = 2.0  # the skull's centre, in neck-to-head lengths above the neck joint

# (zone, from joint, to joint, radius at 1.75 m); the head is its own sphere.
CAPSULES = (
    ("trunk", "Hips", "Spine2", 0.15),
    ("trunk", "Spine2", "Neck", 0.13),
    ("arm", "LeftArm", "LeftForeArm", 0.055),
    ("arm", "LeftForeArm", "LeftFist", 0.05),
    ("arm", "RightArm", "RightForeArm", 0.055),
    ("arm", "RightForeArm", "RightFist", 0.05),
    ("leg", "LeftUpLeg", "LeftLeg", 0.075),
    ("leg", "LeftLeg", "LeftFoot", 0.06),
    ("leg", "RightUpLeg", "RightLeg", 0.075),
    ("leg", "RightLeg", "RightFoot", 0.06),
)


@dataclass(frozen=True)
class BodyShape:
    """The capsules of one skeleton: joint indices ``(C,)`` each end, radii ``(C,)`` m."""

    zones: tuple[str, ...]
    a: NDArray[np.int64]
    b: NDArray[np.int64]
    radius_m: NDArray[np.float64]
    neck: int
    head: int
    head_radius_m: float


def shape_of(names: tuple[str, ...], height_m: float) -> BodyShape:
    """The capsules of a skeleton with joint ``names``, scaled to ``height_m``."""
    s = height_m / ACTOR_HEIGHT_M
    idx = names.index
    return BodyShape(
        tuple(c[0] for c in CAPSULES),
        np.array([idx(c[1]) for c in CAPSULES]),
        np.array([idx(c[2]) for c in CAPSULES]),
        np.array([c[3] * s for c in CAPSULES]),
        idx("Neck"),
        idx("Head"),
        HEAD_RADIUS_M * s,
    )


def head_centre(shape: BodyShape, gpos_m: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(..., 3)`` the centre of the fighter's head from joint positions ``(..., J, 3)``."""
    neck, head = gpos_m[..., shape.neck, :], gpos_m[..., shape.head, :]
    return neck + HEAD_ABOVE_NECK * (head - neck)


def segment_distance(
    p: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Distance from point ``p`` ``(3,)`` to the segments ``a``-``b`` ``(C, 3)``, metres."""
    ab = b - a
    den = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12)
    u = np.clip(np.einsum("ij,ij->i", p - a, ab) / den, 0.0, 1.0)
    return np.asarray(np.linalg.norm(a + u[:, None] * ab - p, axis=-1))


@dataclass(frozen=True)
class Touch:
    """A limb at ``pos_m`` touching the fighter in ``zone``; depth_m: how far inside."""

    zone: str
    depth_m: float


def touch(
    shape: BodyShape,
    gpos_m: NDArray[np.float64],
    pos_m: NDArray[np.float64],
    limb_radius_m: float = LIMB_RADIUS_M,
) -> Touch | None:
    """The deepest touch of a limb sphere at ``pos_m`` on the pose ``gpos_m`` ``(J, 3)``."""
    gaps = segment_distance(pos_m, gpos_m[shape.a], gpos_m[shape.b]) - shape.radius_m
    head_gap = float(np.linalg.norm(pos_m - head_centre(shape, gpos_m))) - shape.head_radius_m
    gaps = np.append(gaps, head_gap) - limb_radius_m
    zones = (*shape.zones, "head")
    arm = [g for g, z in zip(gaps, zones, strict=True) if z == "arm" and g <= 0.0]
    if arm:  # a forearm held on the body is in front of it: the blow meets the arm first
        return Touch("arm", float(-min(arm)))
    i = int(np.argmin(gaps))
    return None if gaps[i] > 0.0 else Touch(zones[i], float(-gaps[i]))
