"""Both legs of a humanoid pose put on given feet: two-bone IK per leg, pure and vectorised.

Glossary
--------
- quaternions are x, y, z, w (as scipy); ``lrot``/``grot`` local/global rotations.
- ``ankle_m``: where the ankle joint (``LeftFoot``/``RightFoot``) should be, world metres.
- ``foot_grot``: the world rotation the foot bone should have there (a planted foot keeps
  the rotation it landed with, so heel and toes stay where they are).
- ``weight``: 0 leaves a leg as posed, 1 puts it exactly on its target; in between, the
  ankle target and the foot rotation are interpolated from the posed ones, so a foot can
  join or leave a plant without a pop.

The knee keeps the side it bulges to in the given pose (its pole is the posed knee's
offset from the hip-ankle line), so correcting a foot never flips a knee; a leg posed
straight takes the foot's forward direction as its pole (knees over toes).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import ik, kinematics, quat
from sparring.server.motion.skeleton import Skeleton

Array = NDArray[np.float64]
KNEE_REST_POLE = np.array([0.0, 0.0, 1.0])  # the humanoid's knees point forward at rest
FOOT_FORWARD = np.array([0.0, 0.0, 1.0])
SIDES = ("Left", "Right")


def leg_joints(skel: Skeleton) -> NDArray[np.int64]:
    """``(2, 4)`` joint indices per side (left, right): hip (UpLeg), knee, ankle, ball."""
    parts = ("UpLeg", "Leg", "Foot", "ToeBase")
    return np.array([[skel.index(s + p) for p in parts] for s in SIDES], dtype=np.int64)


def toe_tips(skel: Skeleton) -> NDArray[np.int64]:
    """``(2,)`` the toe tip joints (left, right)."""
    return np.array([skel.index(s + "ToeTip") for s in SIDES], dtype=np.int64)


FK = tuple[Array, Array]  # (grot (J, 4), gpos (J, 3)) of one pose


def forward(skel: Skeleton, root_m: Array, lrot: Array) -> FK:
    """World rotations and positions of one pose."""
    return kinematics.forward(skel, lrot, kinematics.pose_lpos(skel, root_m))


def refresh_legs(skel: Skeleton, fk: FK, lrot: Array) -> FK:
    """``fk`` of a pose redone for the legs only, after ``lrot`` changed nothing but the
    legs (hip to toe tip, which have no other children): a few products, not a whole FK."""
    grot, gpos = fk[0].copy(), fk[1].copy()
    chain = np.column_stack((leg_joints(skel), toe_tips(skel)))
    for j in chain.T:  # parents first, both sides at once
        parent = skel.parents[j]
        gpos[j] = gpos[parent] + quat.apply(grot[parent], skel.offsets_m[j])
        grot[j] = quat.mul(grot[parent], lrot[j])
    return grot, gpos


def feet_now(fk: FK, skel: Skeleton) -> tuple[Array, Array]:
    """``(2, 3)`` balls of the feet (m) and ``(2, 4)`` foot world rotations of a pose's FK."""
    legs = leg_joints(skel)
    return fk[1][legs[:, 3]], fk[0][legs[:, 2]]


def ankle_for_ball(skel: Skeleton, ball_m: Array, foot_grot: Array) -> Array:
    """``(2, 3)`` ankle positions that put the balls of the feet on ``ball_m`` ``(2, 3)``
    with the feet turned ``foot_grot`` ``(2, 4)``."""
    return np.asarray(ball_m) - quat.apply(foot_grot, skel.offsets_m[leg_joints(skel)[:, 3]])


def _pole(gpos: Array, legs: NDArray[np.int64], foot_grot: Array) -> Array:
    hip, knee, ankle = (gpos[legs[:, k]] for k in range(3))
    axis = ankle - hip
    axis /= np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-12)
    off = (knee - hip) - np.sum((knee - hip) * axis, axis=-1, keepdims=True) * axis
    bent = np.linalg.norm(off, axis=-1, keepdims=True) > 1e-3
    return np.where(bent, off, quat.apply(foot_grot, FOOT_FORWARD))


def place(
    skel: Skeleton,
    root_m: Array,
    lrot: Array,
    ankle_m: Array,
    foot_grot: Array,
    weight: Array,
    fk: FK | None = None,
) -> Array:
    """``lrot`` ``(J, 4)`` with both legs moved towards their feet.

    Args:
        root_m: ``(3,)`` root position, metres; lrot: ``(J, 4)`` local rotations.
        ankle_m: ``(2, 3)`` ankle targets (left, right); foot_grot: ``(2, 4)``.
        weight: ``(2,)`` in [0, 1] per leg.
        fk: the pose's ``forward``, if already computed.

    Returns:
        A new ``(J, 4)``; only the hip, knee and ankle rotations of each leg change, so
        bone lengths and every other joint are untouched.
    """
    w = np.clip(np.asarray(weight, dtype=np.float64), 0.0, 1.0)
    legs = leg_joints(skel)
    grot, gpos = forward(skel, root_m, lrot) if fk is None else fk
    target = gpos[legs[:, 2]] + w[:, None] * (np.asarray(ankle_m) - gpos[legs[:, 2]])
    foot = quat.slerp(grot[legs[:, 2]], np.asarray(foot_grot), w)
    off = skel.offsets_m
    parent = grot[skel.parents[legs[:, 0]]]
    sol = ik.solve(
        gpos[legs[:, 0]],
        target,
        np.linalg.norm(off[legs[:, 1]], axis=-1),
        np.linalg.norm(off[legs[:, 2]], axis=-1),
        _pole(gpos, legs, foot),
    )
    thigh, shin = ik.bone_rotations(
        parent, off[legs[:, 1]], off[legs[:, 2]], KNEE_REST_POLE,
        gpos[legs[:, 0]], sol.mid_m, sol.end_m,
    )  # fmt: skip
    shin_world = quat.mul(quat.mul(parent, thigh), shin)
    out = lrot.copy()
    moved = w > 0.0
    out[legs[moved, 0]] = thigh[moved]
    out[legs[moved, 1]] = shin[moved]
    out[legs[moved, 2]] = quat.mul(quat.inv(shin_world), foot)[moved]
    return out


def clear_toes(
    skel: Skeleton, root_m: Array, lrot: Array, floor_m: float = 0.0, fk: FK | None = None
) -> Array:
    """``lrot`` with each toe bent up at the ball just enough that its tip is not under the
    floor (a foot held flat on a spot while the body turns can tip its toes into it);
    ``fk``: the pose's ``forward``, if already computed."""
    tips = toe_tips(skel)
    balls = leg_joints(skel)[:, 3]
    out = lrot
    fk = forward(skel, root_m, lrot) if fk is None else fk
    for k in range(2):  # small-angle steps: two leave under a millimetre
        if k:
            fk = refresh_legs(skel, fk, out)
        grot, gpos = fk
        deficit = floor_m - gpos[tips, 1]
        if not np.any(deficit > 1e-4):
            return out
        lever = np.maximum(np.linalg.norm(gpos[tips] - gpos[balls], axis=-1), 1e-3)
        angle = np.arcsin(np.clip(deficit / lever, 0.0, 1.0))
        # about toe x up, a positive turn raises the tip (d tip = angle * axis x toe)
        axis = quat.cross(gpos[tips] - gpos[balls], [0.0, 1.0, 0.0])
        axis /= np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-12)
        lift = quat.from_axis_angle(axis, angle)
        out = out.copy()
        world = quat.mul(lift, grot[balls])
        out[balls] = quat.mul(quat.inv(grot[skel.parents[balls]]), world)
    return out
