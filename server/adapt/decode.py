"""Decoding a ``Rep`` onto bodies: scale, fix the feet, rebuild the skeleton from the
feet up (paper 3.3.1).

One call decodes any broadcast of poses and bodies (a clip onto one character,
one frame onto a hundred). The sweep goes by groups, never by joint: feet and
pelvis, the spine (one step per spine level), the rigid parts, then the four
limbs at once, the elbow or knee on the circle of two spheres, on the half-plane
of alpha_i. Orientations come from the representation, each bone swung by the
shortest arc onto the direction its endpoints now give, so twists are kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from server.adapt import body as bd
from server.adapt import limb, spline, vec
from server.adapt.body import Body
from server.adapt.representation import Rep, limb_frames, swivel_refs
from server.motion import humanoid

Array = NDArray[np.float64]
Index = NDArray[np.int64]
#: Height of a toe-base or toe-tip joint standing on the floor (the sole is at 0).
FLOOR_CLEARANCE_M = humanoid.TOE_BASE_HEIGHT_M
_UPPER = np.arange(4, 16)  # Neck .. RightFist: what rides on the chest
_Y = np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True, eq=False)
class FootTargets:
    """Where the feet must be (left, right), for any leading axes.

    Attributes:
        pos_m: ``(..., 2, 3)`` toe-base (ball of the foot) positions; only x and z
            are used: a planted foot stands on the floor.
        weight: ``(..., 2)`` in [0, 1]: 1 = planted there, 0 = free (scaled only).
    """

    pos_m: Array
    weight: Array

    def __post_init__(self) -> None:
        object.__setattr__(self, "pos_m", np.asarray(self.pos_m, dtype=np.float64))
        object.__setattr__(self, "weight", np.asarray(self.weight, dtype=np.float64))
        if self.pos_m.shape[-2:] != (2, 3) or self.weight.shape != self.pos_m.shape[:-1]:
            raise ValueError(
                f"pos_m {self.pos_m.shape} / weight {self.weight.shape}: "
                "expected (..., 2, 3) / (..., 2)"
            )
        if np.any((self.weight < 0.0) | (self.weight > 1.0)):
            raise ValueError("weights must be in [0, 1]")


@dataclass(frozen=True, eq=False)
class Posed:
    """Decoded poses in Cartesian form (the paper's q_scaled).

    Attributes:
        gpos_m: ``(..., J, 3)`` world joint positions, metres.
        grot: ``(..., J, 4)`` world orientations.
        swivel: ``(..., 4, 3)`` unit direction of each limb's elbow/knee half-plane.
    """

    gpos_m: Array
    grot: Array
    swivel: Array

    def __post_init__(self) -> None:
        s = self.gpos_m.shape[:-2]
        if (
            self.gpos_m.shape[-2:] != (bd.J, 3)
            or self.grot.shape != (*s, bd.J, 4)
            or (self.swivel.shape != (*s, 4, 3))
        ):
            raise ValueError("gpos_m (..., J, 3), grot (..., J, 4), swivel (..., 4, 3) disagree")


def _rigid(gpos: Array, grot: Array, joints: Index, bone: Array) -> None:
    par = bd.parents()[joints]
    off = bd.rest_dirs()[joints] * bone[..., joints, None]
    gpos[..., joints, :] = gpos[..., par, :] + vec.rotate(grot[..., par, :], off)


def _feet(ankle: Array, grot: Array, bone: Array, feet: FootTargets) -> Array:
    """Ankles moved so the balls of the feet are where ``feet`` says, above the floor."""
    dirs = bd.rest_dirs()
    bi, ti = bd.TOE_BASES, bd.TOE_TIPS
    off_tb = vec.rotate(grot[..., bd.FEET, :], dirs[bi] * bone[..., bi, None])
    off_tt = vec.rotate(grot[..., bi, :], dirs[ti] * bone[..., ti, None])
    floor_y = FLOOR_CLEARANCE_M - np.minimum(off_tt[..., 1], 0.0)
    free = ankle + off_tb
    planted = np.concatenate((feet.pos_m[..., :1], floor_y[..., None], feet.pos_m[..., 2:]), -1)
    w = feet.weight[..., None]
    tb = w * planted + (1.0 - w) * free
    tb[..., 1] = np.maximum(tb[..., 1], floor_y)
    return tb - off_tb


def _pelvis_drop(hips: Array, ankles: Array, leg_m: Array) -> Array:
    """``(...)`` how far the pelvis must come down for both legs to reach their ankles."""
    v = ankles - hips
    r = limb.MAX_STRETCH * leg_m[..., None]
    n2 = vec.dot(v, v)
    disc = v[..., 1] ** 2 - n2 + r * r
    drop = -v[..., 1] - np.sqrt(np.maximum(disc, 0.0))
    return np.maximum(np.max(np.where(n2 > r * r, drop, 0.0), axis=-1), 0.0)


def _spine(rep: Rep, body: Body, gpos: Array, grot: Array) -> None:
    """Spine1, Spine2, Neck from the spline resampled at this body's bone fractions."""
    w = spline.weights(rep.spine_u, spline.knots(body.spine_m()))
    pts = w @ rep.spine_n
    target = vec.rotate(grot[..., :1, :], vec.unit(pts[..., 2:, :] - pts[..., 1:-1, :]))
    dirs, bone = bd.rest_dirs(), body.bone_m
    cum = np.zeros_like(grot[..., 0, :])
    cum[..., 3] = 1.0
    for k in range(1, len(bd.SPINE) - 1):
        j, child = bd.SPINE[k], bd.SPINE[k + 1]
        rk = vec.qmul(cum, grot[..., j, :])
        corr = vec.between(vec.rotate(rk, dirs[child]), target[..., k - 1, :])
        cum = vec.qmul(corr, cum)
        grot[..., j, :] = vec.qmul(corr, rk)
        gpos[..., child, :] = gpos[..., j, :] + target[..., k - 1, :] * bone[..., child, None]
    grot[..., _UPPER, :] = vec.qmul(cum[..., None, :], grot[..., _UPPER, :])


def _limbs(rep: Rep, body: Body, gpos: Array, grot: Array, ankles: Array) -> Array:
    """Wrists from l_i, ankles as given, then elbows and knees; returns the swivels."""
    a_m, b_m = body.limb_m()
    frames = limb_frames(grot)
    root = gpos[..., bd.LIMB_ROOT, :]
    wrists = (
        root[..., :2, :]
        + vec.rotate(frames[..., :2, :], rep.limb_l[..., :2, :]) * ((a_m + b_m)[..., :2, None])
    )
    ends, _ = limb.reach(root, np.concatenate((wrists, ankles), axis=-2), a_m, b_m)
    swivel = limb.swivel_dir(vec.unit(ends - root), rep.limb_alpha, swivel_refs(frames))
    gpos[..., bd.LIMB_END, :] = ends
    gpos[..., bd.LIMB_MID, :] = limb.middle(root, ends, swivel, a_m, b_m)
    return swivel


def swing_limbs(gpos: Array, grot: Array) -> None:
    """Upper arms, forearms, thighs and shins turned onto their new directions."""
    dirs = bd.rest_dirs()
    for j, child in ((bd.LIMB_ROOT, bd.LIMB_MID), (bd.LIMB_MID, bd.LIMB_END)):
        cur = vec.rotate(grot[..., j, :], dirs[child])
        corr = vec.between(cur, gpos[..., child, :] - gpos[..., j, :])
        grot[..., j, :] = vec.qmul(corr, grot[..., j, :])


def decode(rep: Rep, body: Body, feet: FootTargets | None = None) -> Posed:
    """Poses of ``rep`` on ``body`` (leading shapes broadcast), feet fixed to ``feet``."""
    shape = np.broadcast_shapes(rep.shape, body.shape)
    bone = np.broadcast_to(body.bone_m, (*shape, bd.J))
    grot = np.array(np.broadcast_to(rep.rot, (*shape, bd.J, 4)))
    gpos = np.zeros((*shape, bd.J, 3))
    leg_m = body.leg_m()
    gpos[..., 0, :] = rep.root_n * leg_m[..., None]
    _rigid(gpos, grot, bd.RIGID_ROOTS[2:], bone)
    hips = gpos[..., bd.RIGID_ROOTS[2:], :]
    ankles = hips + vec.rotate(grot[..., :1, :], rep.limb_l[..., 2:, :]) * leg_m[..., None, None]
    if feet is not None:
        ankles = _feet(ankles, grot, bone, feet)
    drop = _pelvis_drop(hips, ankles, np.broadcast_to(leg_m, shape))
    gpos[..., 0, :] -= drop[..., None] * _Y
    _rigid(gpos, grot, bd.SPINE[1:2], bone)
    _spine(rep, body, gpos, grot)
    _rigid(gpos, grot, bd.RIGID_UPPER, bone)
    _rigid(gpos, grot, bd.RIGID_ROOTS, bone)
    swivel = _limbs(rep, body, gpos, grot, ankles)
    for group in (bd.FISTS, bd.TOE_BASES, bd.TOE_TIPS):
        _rigid(gpos, grot, group, bone)
    swing_limbs(gpos, grot)
    return Posed(gpos, grot, swivel)


def local(posed: Posed, body: Body) -> tuple[Array, Array]:
    """Local rotations and translations ``(..., J, 4)``, ``(..., J, 3)`` for a BVH on ``body``."""
    grot = posed.grot
    lrot = grot.copy()
    par = bd.parents()[1:]
    lrot[..., 1:, :] = vec.qmul(grot[..., par, :] * np.array([-1.0, -1, -1, 1]), grot[..., 1:, :])
    lpos = np.array(np.broadcast_to(body.offsets_m(), posed.gpos_m.shape))
    lpos[..., 0, :] = posed.gpos_m[..., 0, :]
    return lrot, lpos
