"""The humanoid topology shared by the built-in actor and every character.

A character is this hierarchy with its own segment lengths: each bone's rest
direction is fixed here (a T-pose facing +Z, +X the character's left, Y up), its
length comes from the character's ``segments_m``. Left and right bones share a
segment, so characters are symmetric. The strike points are joints (``LeftFist``,
``LeftToeTip``...), so any BVH reader finds them by name.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion.skeleton import Skeleton

#: Height of the ball-of-foot joint above the floor in the rest pose, metres (the sole is at 0).
TOE_BASE_HEIGHT_M = 0.025

# name, parent, segment, rest direction (unit vector after normalisation)
_BONES: tuple[tuple[str, str | None, str | None, tuple[float, float, float]], ...] = (
    ("Hips", None, None, (0.0, 1.0, 0.0)),
    ("Spine", "Hips", "abdomen", (0.0, 1.0, 0.0)),
    ("Spine1", "Spine", "waist", (0.0, 1.0, 0.0)),
    ("Spine2", "Spine1", "chest", (0.0, 1.0, 0.0)),
    ("Neck", "Spine2", "upper_chest", (0.0, 1.0, 0.0)),
    ("Head", "Neck", "neck", (0.0, 1.0, 0.0)),
    ("LeftShoulder", "Spine2", "sternum", (0.02, 0.14, 0.0)),
    ("LeftArm", "LeftShoulder", "clavicle", (1.0, 0.0, 0.0)),
    ("LeftForeArm", "LeftArm", "upper_arm", (1.0, 0.0, 0.0)),
    ("LeftHand", "LeftForeArm", "forearm", (1.0, 0.0, 0.0)),
    ("LeftFist", "LeftHand", "hand", (1.0, 0.0, 0.0)),
    ("RightShoulder", "Spine2", "sternum", (-0.02, 0.14, 0.0)),
    ("RightArm", "RightShoulder", "clavicle", (-1.0, 0.0, 0.0)),
    ("RightForeArm", "RightArm", "upper_arm", (-1.0, 0.0, 0.0)),
    ("RightHand", "RightForeArm", "forearm", (-1.0, 0.0, 0.0)),
    ("RightFist", "RightHand", "hand", (-1.0, 0.0, 0.0)),
    ("LeftUpLeg", "Hips", "hip", (0.09, -0.07, 0.0)),
    ("LeftLeg", "LeftUpLeg", "thigh", (0.0, -1.0, 0.0)),
    ("LeftFoot", "LeftLeg", "shin", (0.0, -1.0, 0.0)),
    ("LeftToeBase", "LeftFoot", "foot", (0.0, -0.055, 0.125)),
    ("LeftToeTip", "LeftToeBase", "toe", (0.0, 0.0, 1.0)),
    ("RightUpLeg", "Hips", "hip", (-0.09, -0.07, 0.0)),
    ("RightLeg", "RightUpLeg", "thigh", (0.0, -1.0, 0.0)),
    ("RightFoot", "RightLeg", "shin", (0.0, -1.0, 0.0)),
    ("RightToeBase", "RightFoot", "foot", (0.0, -0.055, 0.125)),
    ("RightToeTip", "RightToeBase", "toe", (0.0, 0.0, 1.0)),
)

JOINTS: tuple[str, ...] = tuple(b[0] for b in _BONES)
SEGMENTS: tuple[str, ...] = tuple(dict.fromkeys(b[2] for b in _BONES if b[2] is not None))

#: Strike points by role; "left" is the character's own left.
STRIKE_JOINTS: dict[str, str] = {
    "fist_left": "LeftFist",
    "fist_right": "RightFist",
    "foot_left": "LeftToeTip",
    "foot_right": "RightToeTip",
}

#: Limb chains used by adaptation and annotation: root of limb, middle, end, strike point.
LIMBS: dict[str, tuple[str, str, str, str]] = {
    "arm_left": ("LeftArm", "LeftForeArm", "LeftHand", "LeftFist"),
    "arm_right": ("RightArm", "RightForeArm", "RightHand", "RightFist"),
    "leg_left": ("LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeTip"),
    "leg_right": ("RightUpLeg", "RightLeg", "RightFoot", "RightToeTip"),
}

_SPINE_UP = ("abdomen", "waist", "chest", "upper_chest", "neck", "head")


def _directions() -> NDArray[np.float64]:
    d = np.array([b[3] for b in _BONES], dtype=np.float64)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def _check_segments(segments_m: dict[str, float]) -> None:
    missing = [s for s in SEGMENTS if s not in segments_m]
    unknown = [s for s in segments_m if s not in SEGMENTS and s != "head"]
    if missing or unknown:
        raise ValueError(f"segments: missing {missing}, unknown {unknown}")
    bad = [s for s, v in segments_m.items() if not (np.isfinite(v) and 0.0 < v < 2.0)]
    if bad:
        raise ValueError(f"segment lengths must be in (0, 2) m: {bad}")


def hips_height_m(segments_m: dict[str, float]) -> float:
    """Rest height of the Hips joint that puts the balls of the feet on the floor."""
    d = _directions()
    hip, foot = JOINTS.index("LeftUpLeg"), JOINTS.index("LeftToeBase")
    drop = (
        -d[hip, 1] * segments_m["hip"]
        + segments_m["thigh"]
        + segments_m["shin"]
        - d[foot, 1] * segments_m["foot"]
    )
    return float(TOE_BASE_HEIGHT_M + drop)


def standing_height_m(segments_m: dict[str, float]) -> float:
    """Top of the head above the floor in the rest pose, metres."""
    return hips_height_m(segments_m) + sum(segments_m[s] for s in _SPINE_UP)


def build_skeleton(segments_m: dict[str, float]) -> Skeleton:
    """The humanoid skeleton with these segment lengths, in its rest pose.

    ``segments_m`` maps every name in ``SEGMENTS`` plus ``"head"`` (neck-to-crown,
    an End Site) to a length in metres.
    """
    _check_segments(segments_m)
    d = _directions()
    lengths = np.array([0.0 if b[2] is None else segments_m[b[2]] for b in _BONES])
    offsets = d * lengths[:, None]
    offsets[0] = (0.0, hips_height_m(segments_m), 0.0)
    parents = np.array([-1 if b[1] is None else JOINTS.index(b[1]) for b in _BONES])
    root = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
    chans = (root,) + (("Zrotation", "Xrotation", "Yrotation"),) * (len(JOINTS) - 1)
    hand = segments_m["hand"]
    ends = [
        ("Head", (0.0, segments_m["head"], 0.0)),
        ("LeftFist", (0.25 * hand, 0.0, 0.0)),
        ("RightFist", (-0.25 * hand, 0.0, 0.0)),
        ("LeftToeTip", (0.0, 0.0, 0.02)),
        ("RightToeTip", (0.0, 0.0, 0.02)),
    ]
    return Skeleton(
        JOINTS,
        parents,
        offsets,
        chans,
        np.array([JOINTS.index(n) for n, _ in ends]),
        np.array([o for _, o in ends]),
    )
