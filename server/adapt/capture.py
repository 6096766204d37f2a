"""Captures on any skeleton (via a joint map) onto the humanoid topology, then encoded.

A capture's roles (hips, chest, shoulders, elbows... per ``sparring.server.motion.joint_map``)
give positions; each humanoid segment's orientation is built from two of them (the
bone, and a second direction: the limb's hinge normal, the shoulder or hip line,
the chest's up), so any rest pose works, T-pose or not. The capture's own lengths
are measured from the same positions, so ``encode`` normalises by the performer's
body, not the actor's. Offline (per clip), not on the tick.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sparring.server.adapt import body as bd
from sparring.server.adapt import spline, vec
from sparring.server.adapt.body import Body
from sparring.server.adapt.representation import Rep, encode
from sparring.server.motion import kinematics, quat
from sparring.server.motion.joint_map import JointMap
from sparring.server.motion.motion import Motion

Array = NDArray[np.float64]
X, Y = np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
#: Spine fractions of the library actor (abdomen, waist, chest, upper chest).
SPINE_FRACTIONS = np.array([0.1, 0.1, 0.12, 0.16])


def _frame(primary: Array, secondary: Array, p_rest: Array, s_rest: Array) -> Array:
    """Quaternions turning the rest pair (``p_rest``, ``s_rest``) onto the world pair."""

    def basis(a: Array, b: Array) -> Array:
        a = vec.unit(a)
        b = vec.unit(b - vec.dot(b, a)[..., None] * a)
        return np.stack((a, b, vec.cross(a, b)), axis=-1)

    m = basis(primary, secondary) @ np.swapaxes(basis(p_rest, s_rest), -1, -2)
    return quat.from_matrix(m)


def _hinge(a: Array, b: Array, fallback: Array) -> Array:
    """Normal of the bend between bones ``a`` and ``b``, easing to ``fallback`` as they
    straighten (so it never flips through an undefined plane)."""
    k = 0.05 * vec.norm(a)[..., None] * vec.norm(b)[..., None]
    return vec.cross(a, b) + k * vec.unit(fallback)


def _nonzero(v: Array, fallback: Array) -> Array:
    """``v``, or ``fallback`` where the rig has no such bone (ACCAD's fist = hand)."""
    return np.where((vec.norm(v) < 1e-6)[..., None], fallback, v)


def humanoid_pose(r: dict[str, Array]) -> tuple[Array, Array]:
    """Humanoid world orientations ``(F, J, 4)`` and lengths ``(J,)`` from role positions."""
    lat_hip = r["hip_left"] - r["hip_right"]
    lat_sh = r["shoulder_left"] - r["shoulder_right"]
    chest_up = r["neck"] - r["chest"]
    pts = np.stack([r["hips"], r["spine"], r["chest"], r["neck"]], axis=-2)
    seg = np.median(vec.norm(np.diff(pts, axis=-2)), axis=0)
    u = spline.knots(seg)
    v = spline.knots(SPINE_FRACTIONS)
    spine = spline.weights(u, v) @ pts  # (F, 5, 3)
    rot = np.zeros((pts.shape[0], bd.J, 4))
    length = np.zeros(bd.J)
    length[bd.SPINE[1:]] = SPINE_FRACTIONS / SPINE_FRACTIONS.sum() * seg.sum()
    blend = (0.0, 0.33, 0.67, 1.0)  # twist spread from the hip line to the shoulder line
    for k, lat in enumerate((1.0 - b) * lat_hip + b * lat_sh for b in blend):
        rot[:, bd.SPINE[k]] = _frame(spine[:, k + 1] - spine[:, k], lat, Y, X)
    head = r["head"] - r["neck"]
    rot[:, 4] = rot[:, 5] = _frame(head, lat_sh, Y, X)
    length[5] = np.median(vec.norm(head))
    for side, sgn in (("left", 1.0), ("right", -1.0)):
        _arm(r, side, sgn, chest_up, rot, length)
        _leg(r, side, lat_hip, rot, length)
    return rot, length


def _arm(r: dict[str, Array], side: str, sgn: float, up: Array, rot: Array, ln: Array) -> None:
    j0 = 6 if side == "left" else 11
    names = ("clavicle", "shoulder", "elbow", "wrist", "fist")
    cl, sh, el, wr, fi = (r[f"{n}_{side}"] for n in names)
    upper, fore = el - sh, wr - el
    hand = _nonzero(fi - wr, fore)
    n = _hinge(upper, fore, -sgn * up)
    rot[:, j0] = _frame(sh - cl, up, sgn * X, Y)
    for j, bone in ((j0 + 1, upper), (j0 + 2, fore), (j0 + 3, hand), (j0 + 4, hand)):
        rot[:, j] = _frame(bone, n, sgn * X, -sgn * Y)
    ln[j0] = np.median(vec.norm(cl - r["chest"]))
    ln[j0 + 1 : j0 + 4] = [np.median(vec.norm(b)) for b in (sh - cl, upper, fore)]
    ln[j0 + 4] = np.median(vec.norm(fi - wr)) or 0.3 * ln[j0 + 3]


def _leg(r: dict[str, Array], side: str, lat: Array, rot: Array, ln: Array) -> None:
    j0 = 16 if side == "left" else 21
    hp, kn, an, to, tt = (r[f"{n}_{side}"] for n in ("hip", "knee", "ankle", "toe", "toe_tip"))
    thigh, shin, foot = kn - hp, an - kn, to - an
    toe = _nonzero(tt - to, foot * np.array([1.0, 0, 1]))  # no toe bone: toes flat
    n = _hinge(thigh, shin, lat)
    foot_rest = bd.rest_dirs()[j0 + 3]
    rot[:, j0] = _frame(thigh, n, -Y, X)
    rot[:, j0 + 1] = _frame(shin, n, -Y, X)
    rot[:, j0 + 2] = _frame(foot, n, foot_rest, X)
    rot[:, j0 + 3] = rot[:, j0 + 4] = _frame(toe, n, np.array([0.0, 0, 1]), X)
    ln[j0] = np.median(vec.norm(hp - r["hips"]))
    ln[j0 + 1 : j0 + 4] = [np.median(vec.norm(b)) for b in (thigh, shin, foot)]
    ln[j0 + 4] = np.median(vec.norm(tt - to)) or 0.4 * ln[j0 + 3]


def roles(motion: Motion, jm: JointMap) -> dict[str, Array]:
    """Role -> ``(F, 3)`` world positions of a capture."""
    gpos = kinematics.positions(motion)
    return {role: gpos[:, jm.index[i]] for i, role in enumerate(jm.names)}


def to_humanoid(motion: Motion, jm: JointMap) -> tuple[Array, Array, Body]:
    """World positions and orientations on the humanoid topology with the capture's
    lengths, FK-consistent, and that body."""
    r = roles(motion, jm)
    rot, length = humanoid_pose(r)
    body = Body(length, np.asarray(np.median(r["hips"][:, 1])))
    lpos = np.broadcast_to(body.offsets_m(), (*rot.shape[:-1], 3)).copy()
    lpos[:, 0] = r["hips"]
    grot, gpos = _fk(rot, lpos)
    return gpos, grot, body


def _fk(grot: Array, lpos: Array) -> tuple[Array, Array]:
    lrot = grot.copy()
    par = bd.parents()[1:]
    lrot[:, 1:] = quat.mul(quat.inv(grot[:, par]), grot[:, 1:])
    _, gpos = kinematics.forward(bd.reference_skeleton(), lrot, lpos)
    return grot, gpos


def encode_capture(motion: Motion, jm: JointMap) -> tuple[Rep, Array]:
    """The representation of a capture, and its humanoid positions ``(F, J, 3)``."""
    gpos, grot, body = to_humanoid(motion, jm)
    return encode(gpos, grot, body), gpos


def to_root_frame(gpos_m: Array, grot: Array, frame: int = 0) -> tuple[Array, Array]:
    """The poses in the root frame of ``frame``: the floor under its pelvis at the origin,
    its pelvis facing +Z (positions ``(F, J, 3)``, orientations ``(F, J, 4)``)."""
    fwd = vec.rotate(grot[frame, 0], np.array([0.0, 0, 1]))
    yaw = quat.yaw_rotation(-np.arctan2(fwd[0], fwd[2]))
    origin = gpos_m[frame, 0] * np.array([1.0, 0, 1])
    return vec.rotate(yaw, gpos_m - origin), vec.qmul(yaw, grot)
