"""Timeline -> Motion: forward kinematics of the keyed joints, IK for arms and planted feet.

Arms: each fist is put on its keyed target by two-bone IK (shoulder-elbow-fist, the
wrist kept straight), the elbow towards its keyed direction. Legs: while a foot is
in contact it is planted flat, ball on its spot, and the leg solved by two-bone IK
with the knee over the toes; around lift-off and touch-down the leg blends (C1 ramp
of ``BLEND_S``) between that solution and its keyed rotations.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

from sparring.server.library.authoring import interp
from sparring.server.library.authoring.keyframes import FEET, FISTS, Contact, rotvec_to_quat
from sparring.server.library.authoring.timeline import Timeline
from sparring.server.motion import humanoid, ik, kinematics, quat
from sparring.server.motion.motion import Motion
from sparring.server.motion.skeleton import Skeleton

Array = NDArray[np.float64]
BLEND_S = 0.12
STEP_MAX_S = 0.5
STEP_LIFT_M = 0.07
FLOOR_CLEARANCE_M = 0.004
_ELBOW_REST_POLE = np.array([0.0, 0.0, -1.0])  # T-pose: elbows point back
_KNEE_REST_POLE = np.array([0.0, 0.0, 1.0])  # knees point forward


def _contact_weight(c: Contact, t_s: Array) -> Array:
    ramp_in = interp.smoothstep((t_s - c.from_s + BLEND_S) / BLEND_S)
    ramp_out = interp.smoothstep((c.to_s + BLEND_S - t_s) / BLEND_S)
    return np.where((t_s <= c.to_s) & (c.from_s <= 0.0), 1.0, np.minimum(ramp_in, ramp_out))


def _step(a: Contact, b: Contact, t_s: Array, toe: Array, yaw: Array) -> NDArray[np.bool_]:
    """Carry the foot from ``a``'s spot to ``b``'s along a lifted arc; frames inside."""
    inside = (t_s > a.to_s) & (t_s < b.from_s)
    u = (t_s[inside] - a.to_s) / (b.from_s - a.to_s)
    # The foot leaves the floor before it travels and lands before it stops
    # travelling (lift ~ u^1.5, travel ~ u^3 at the ends): no gliding on the floor.
    s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
    xz = np.outer(1.0 - s, a.toe_xz_m) + np.outer(s, b.toe_xz_m)
    lift = STEP_LIFT_M * np.sin(np.pi * u) ** 1.5
    toe[inside] = np.stack((xz[:, 0], humanoid.TOE_BASE_HEIGHT_M + lift, xz[:, 1]), 1)
    yaw[inside] = (1.0 - s) * a.yaw_rad + s * b.yaw_rad
    return inside


def contact_weights(
    contacts: tuple[Contact, ...], foot: str, t_s: Array
) -> tuple[Array, Array, Array]:
    """Per frame: planted weight ``(F,)`` in [0, 1], ball position ``(F, 3)``, heading ``(F,)``.

    The weight is 1 inside a contact and ramps to 0 over ``BLEND_S`` outside it; two
    contacts of a foot at most ``STEP_MAX_S`` apart make a step (weight 1, the ball
    carried between the spots on an arc), longer gaps leave the leg to its keys.
    """
    mine = sorted((c for c in contacts if c.foot == foot), key=lambda c: c.from_s)
    w, toe, yaw = np.zeros(len(t_s)), np.zeros((len(t_s), 3)), np.zeros(len(t_s))
    for c in mine:
        wc = _contact_weight(c, t_s)
        take = wc > w
        w = np.where(take, wc, w)
        toe[take] = (c.toe_xz_m[0], humanoid.TOE_BASE_HEIGHT_M, c.toe_xz_m[1])
        yaw[take] = c.yaw_rad
    for a, b in itertools.pairwise(mine):
        if b.from_s - a.to_s <= STEP_MAX_S:
            w[_step(a, b, t_s, toe, yaw)] = 1.0
    return w, toe, yaw


def _keyed(skel: Skeleton, tl: Timeline) -> tuple[Array, Array]:
    ch = tl.channels
    lrot = quat.identity((tl.n_frames, skel.n_joints))
    for name, rv in ch.items():
        if name.startswith("rot:") and name != "rot:Hips":
            lrot[:, skel.index(name[4:])] = rotvec_to_quat(rv)
    lrot[:, 0] = quat.mul(quat.yaw_rotation(ch["yaw"][:, 0]), rotvec_to_quat(ch["rot:Hips"]))
    lpos = np.broadcast_to(skel.offsets_m, (tl.n_frames, skel.n_joints, 3)).copy()
    lpos[:, 0] = ch["root"]
    return lrot, lpos


def _solve_arm(skel: Skeleton, tl: Timeline, fist: str, lrot: Array, lpos: Array) -> Array:
    side = fist[: -len("Fist")]
    arm, fore, hand = (skel.index(side + n) for n in ("Arm", "ForeArm", "Hand"))
    grot, gpos = kinematics.forward(skel, lrot, lpos)
    off = skel.offsets_m
    lower = off[hand] + off[skel.index(fist)]
    target = gpos[:, 0] + tl.channels["fist:" + fist]
    sol = ik.solve(
        gpos[:, arm],
        target,
        np.linalg.norm(off[fore]),
        np.linalg.norm(lower),
        tl.channels["elbow:" + fist],
    )
    par = grot[:, skel.parents[arm]]
    lrot[:, arm], lrot[:, fore] = ik.bone_rotations(
        par, off[fore], lower, _ELBOW_REST_POLE, gpos[:, arm], sol.mid_m, sol.end_m
    )
    lrot[:, hand] = quat.identity()
    return sol.residual_m


def _solve_leg(skel: Skeleton, tl: Timeline, foot: str, lrot: Array, lpos: Array) -> Array:
    up, knee, ankle, ball = (skel.index(foot + n) for n in ("UpLeg", "Leg", "Foot", "ToeBase"))
    t: Array = np.arange(tl.n_frames, dtype=np.float64) * tl.frame_time_s
    w, toe, yaw = contact_weights(tl.contacts, foot, t)
    if not np.any(w > 0.0):
        return np.zeros(tl.n_frames)
    grot, gpos = kinematics.forward(skel, lrot, lpos)
    off = skel.offsets_m
    if "ankle:" + foot in tl.channels:
        _swing_ik(skel, tl, foot, lrot, grot, gpos)
    heading = quat.yaw_rotation(yaw)
    target = toe - quat.apply(heading, off[ball])
    pole = quat.apply(heading, [0.0, 0.0, 1.0])
    sol = ik.solve(gpos[:, up], target, np.linalg.norm(off[knee]), np.linalg.norm(off[ankle]), pole)
    thigh, shin = ik.bone_rotations(
        grot[:, 0], off[knee], off[ankle], _KNEE_REST_POLE, gpos[:, up], sol.mid_m, sol.end_m
    )
    shin_world = quat.mul(quat.mul(grot[:, 0], thigh), shin)
    foot_l = quat.mul(quat.inv(shin_world), heading)
    planted = np.stack([thigh, shin, foot_l, quat.identity((len(t),))], 1)
    joints = [up, knee, ankle, ball]
    lrot[:, joints] = quat.slerp(lrot[:, joints], planted, np.broadcast_to(w[:, None], (len(t), 4)))
    _clear_floor(skel, foot, lrot, lpos, w < 1.0)
    return np.where(w >= 1.0, sol.residual_m, 0.0)


def _clear_floor(
    skel: Skeleton, foot: str, lrot: Array, lpos: Array, airborne: NDArray[np.bool_]
) -> None:
    """Lift the toes of an airborne foot that would dip under the floor (ankle flexion)."""
    ankle = skel.index(foot + "Foot")
    toes = [skel.index(foot + n) for n in ("ToeBase", "ToeTip")]
    for _ in range(3):  # small-angle steps converge in two or three
        gpos = kinematics.forward(skel, lrot, lpos)[1]
        low = gpos[:, toes].min(axis=1)
        deficit = np.where(airborne, np.maximum(FLOOR_CLEARANCE_M - low[:, 1], 0.0), 0.0)
        if not np.any(deficit > 0.0):
            return
        lever = np.maximum(np.linalg.norm((low - gpos[:, ankle])[:, [0, 2]], axis=1), 0.05)
        angle = -np.arcsin(np.minimum(deficit / lever, 1.0))
        lift = quat.from_axis_angle(np.array([1.0, 0.0, 0.0]), angle)
        lrot[:, ankle] = quat.mul(lrot[:, ankle], lift)


def _swing_ik(
    skel: Skeleton, tl: Timeline, foot: str, lrot: Array, grot: Array, gpos: Array
) -> None:
    """The airborne leg on its keyed ankle target and knee direction."""
    up, knee, ankle = (skel.index(foot + n) for n in ("UpLeg", "Leg", "Foot"))
    off = skel.offsets_m
    target = gpos[:, 0] + tl.channels["ankle:" + foot]
    sol = ik.solve(
        gpos[:, up],
        target,
        np.linalg.norm(off[knee]),
        np.linalg.norm(off[ankle]),
        tl.channels["knee:" + foot],
    )
    lrot[:, up], lrot[:, knee] = ik.bone_rotations(
        grot[:, 0], off[knee], off[ankle], _KNEE_REST_POLE, gpos[:, up], sol.mid_m, sol.end_m
    )


def solve(skel: Skeleton, tl: Timeline) -> tuple[Motion, dict[str, float]]:
    """The clip's motion and its worst IK residuals in metres (``{"LeftFist": ...}``)."""
    lrot, lpos = _keyed(skel, tl)
    residual: dict[str, float] = {}
    for foot in FEET:
        residual[foot + "Foot"] = float(np.max(_solve_leg(skel, tl, foot, lrot, lpos)))
    for fist in FISTS:
        residual[fist] = float(np.max(_solve_arm(skel, tl, fist, lrot, lpos)))
    return Motion(skel, lrot, lpos, tl.frame_time_s), residual
