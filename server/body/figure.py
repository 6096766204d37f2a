"""A character's body as solids on its rest skeleton: where each part is and how thick.

Lengths come from the skeleton (every solid spans the joints it covers), thickness from the
character's proportions: limb girths scale with height times *breadth*, the character's
shoulder and hip widths relative to its height compared with the master's (the stocky one
comes out about 1.3 times as broad, the lanky one 0.8). The trunk is as wide as the
skeleton's own shoulders and hips, the skull as big as its head segment. The radii below
are the master's (1.75 m), in metres. Works on the humanoid topology
(``sparring.server.motion.humanoid``); any other skeleton is a ``ValueError`` naming the
missing joints.
"""

from __future__ import annotations

import numpy as np

from sparring.server.body.shapes import BOX, ELLIPSOID, LIMB, Array, Solid
from sparring.server.motion import humanoid, kinematics
from sparring.server.motion.characters import Character

REFERENCE_HEIGHT_M = 1.75
_SHOULDER_RATIO = 0.18 / REFERENCE_HEIGHT_M  # the master's shoulder joint x over height
_HIP_RATIO = 0.09 / REFERENCE_HEIGHT_M
SOLE_M = 0.003  # the sole's height in the rest pose: just over the floor


class Rest:
    """Rest-pose joint positions by name, with the character's scales."""

    def __init__(self, character: Character) -> None:
        skeleton = character.skeleton
        missing = sorted(set(humanoid.JOINTS) - set(skeleton.names))
        if missing:
            raise ValueError(f"{character.name}: not a humanoid skeleton, missing {missing}")
        self.index = {n: i for i, n in enumerate(skeleton.names)}
        self.pos = kinematics.rest_positions(skeleton)
        self.head_m = character.segments_m["head"]
        height = character.height_m
        shoulder = abs(self["LeftArm"][0]) / height / _SHOULDER_RATIO
        hip = abs(self["LeftUpLeg"][0]) / height / _HIP_RATIO
        self.breadth = 0.5 * (shoulder + hip)
        self.girth = height / REFERENCE_HEIGHT_M * self.breadth

    def __getitem__(self, name: str) -> Array:
        return np.asarray(self.pos[self.index[name]])

    def j(self, name: str) -> int:
        return self.index[name]


def solids(character: Character) -> list[Solid]:
    """The body's solids, trunk first (later solids blend into earlier ones)."""
    r = Rest(character)
    out = _trunk(r) + _head(r)
    for side, sign in (("Left", 1.0), ("Right", -1.0)):
        out += _arm(r, side) + _leg(r, side, sign)
    return out


def _v(x: float, y: float, z: float) -> Array:
    return np.array([x, y, z], dtype=np.float64)


def _trunk(r: Rest) -> list[Solid]:
    g, b = r.girth, r.breadth
    hips, spine, spine1, spine2, neck = (
        r[n] for n in ("Hips", "Spine", "Spine1", "Spine2", "Neck")
    )
    hip_w = abs(r["LeftUpLeg"][0]) + 0.06 * g
    chest_w = abs(r["LeftArm"][0]) * 0.8
    chest_h = 0.5 * float(np.linalg.norm(neck - spine2)) + 0.05 * g
    up = _v(0.0, 1.0, 0.0)
    return [
        Solid(ELLIPSOID, r.j("Hips"), hips + _v(0, -0.02, -0.01) * g,
              size=_v(hip_w, 0.1 * g, 0.1 * g), blend_m=0.0),
        Solid(ELLIPSOID, r.j("Spine"), (spine + spine1) / 2,
              size=_v(0.82 * chest_w, 0.11 * g, 0.095 * g), blend_m=0.06 * g),
        Solid(ELLIPSOID, r.j("Spine1"), (spine1 + spine2) / 2 + 0.02 * up,
              size=_v(0.92 * chest_w, 0.12 * g, 0.1 * g), blend_m=0.05 * g),
        Solid(ELLIPSOID, r.j("Spine2"), (spine2 + neck) / 2 - 0.01 * up,
              size=_v(chest_w, chest_h, 0.105 * b), blend_m=0.05 * g),
        Solid(LIMB, r.j("Neck"), neck - 0.03 * up, r["Head"] + 0.02 * up, ra=0.06 * g,
              rb=0.05 * g, paint="skin", blend_m=0.03 * g),
    ]  # fmt: skip


def _head(r: Rest) -> list[Solid]:
    h = r.head_m
    skull = r["Head"] + _v(0.0, 0.44 * h, 0.012)  # its top at the crown
    nose = _v(0.0, skull[1] - 0.08 * h, skull[2] + 0.52 * h - 0.01)
    owner = r.j("Head")
    return [
        Solid(ELLIPSOID, owner, skull, size=_v(0.43, 0.56, 0.52) * h, paint="head",
              blend_m=0.025),
        Solid(ELLIPSOID, owner, skull + _v(0.0, -0.3, 0.2) * h, size=_v(0.3, 0.25, 0.32) * h,
              paint="head", blend_m=0.03),  # jaw and chin
        Solid(ELLIPSOID, owner, nose, size=_v(0.07, 0.11, 0.1) * h, paint="skin",
              blend_m=0.012),  # the nose: the face's direction, in profile too
    ]  # fmt: skip


def _arm(r: Rest, side: str) -> list[Solid]:
    g = r.girth
    names = ("Shoulder", "Arm", "ForeArm", "Hand", "Fist")
    clav, arm, fore, hand, fist = (r[side + n] for n in names)
    out = _v(float(np.sign(arm[0])), 0.0, 0.0)
    reach = float(np.linalg.norm(fist - hand)) + 0.018 * g  # knuckles just past the strike point
    return [
        Solid(LIMB, r.j(side + "Shoulder"), clav + 0.5 * (arm - clav), arm, ra=0.065 * g,
              rb=0.052 * g, flat=_v(0.0, 1.0, 0.0), depth=0.85, blend_m=0.04 * g),
        Solid(LIMB, r.j(side + "Arm"), arm, fore, ra=0.05 * g, rb=0.038 * g, blend_m=0.025 * g),
        Solid(LIMB, r.j(side + "ForeArm"), fore, hand, ra=0.041 * g, rb=0.03 * g, split=0.55,
              blend_m=0.02 * g),
        Solid(BOX, r.j(side + "Hand"), hand + out * (reach / 2 - 0.005),
              size=_v(reach / 2 + 0.005, 0.028 * g, 0.045 * g), ra=0.02 * g, paint="skin",
              blend_m=0.02 * g),
    ]  # fmt: skip


def _leg(r: Rest, side: str, sign: float) -> list[Solid]:
    g = r.girth
    names = ("UpLeg", "Leg", "Foot", "ToeBase", "ToeTip")
    up, knee, ankle, ball, tip = (r[side + n] for n in names)
    # Thighs stay apart (a web between them would tear when one leg kicks).
    thigh = min(0.078 * g, 0.8 * abs(up[0]))
    foot_w = 0.045 * g
    heel = ankle[2] - 0.06 * g
    top = ankle[1] + 0.01
    front = tip[2] + 0.015
    toe_h = 0.021  # half the toes' height: the toe tip joint sits mid-way
    return [
        Solid(LIMB, r.j(side + "UpLeg"), up, knee, ra=thigh, rb=0.052 * g, blend_m=0.03 * g),
        Solid(LIMB, r.j(side + "Leg"), knee, ankle, ra=0.054 * g, rb=0.035 * g, split=0.72,
              blend_m=0.025 * g),
        Solid(BOX, r.j(side + "Foot"),
              _v(ankle[0] + sign * 0.005, (SOLE_M + top) / 2, (heel + ball[2]) / 2),
              size=_v(foot_w, (top - SOLE_M) / 2, (ball[2] - heel) / 2), ra=0.022 * g,
              paint="skin", blend_m=0.02 * g),
        Solid(BOX, r.j(side + "ToeBase"),
              _v(ball[0] + sign * 0.005, SOLE_M + toe_h, (ball[2] + front) / 2 - 0.01),
              size=_v(0.95 * foot_w, toe_h, (front - ball[2]) / 2 + 0.01), ra=0.015,
              paint="skin", blend_m=0.015),
    ]  # fmt: skip
