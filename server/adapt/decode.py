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
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from sparring.server.adapt import body as bd
from sparring.server.adapt import limb, spline, vec
from sparring.server.adapt.body import Body
from sparring.server.adapt.representation import Rep, swivel_refs_mat
from sparring.server.motion import humanoid

Array = NDArray[np.float64]
Index = NDArray[np.int64]
#: Height of a toe-base or toe-tip joint standing on the floor (the sole is at 0).
FLOOR_CLEARANCE_M = humanoid.TOE_BASE_HEIGHT_M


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
        rot_m: ``(..., J, 3, 3)`` world orientations as rotation matrices (the
            quaternions ``grot`` are derived on demand: the hot path never needs them).
        swivel: ``(..., 4, 3)`` unit direction of each limb's elbow/knee half-plane.
    """

    gpos_m: Array
    rot_m: Array
    swivel: Array

    def __post_init__(self) -> None:
        s = self.gpos_m.shape[:-2]
        if (
            self.gpos_m.shape[-2:] != (bd.J, 3)
            or self.rot_m.shape != (*s, bd.J, 3, 3)
            or (self.swivel.shape != (*s, 4, 3))
        ):
            raise ValueError(
                "gpos_m (..., J, 3), rot_m (..., J, 3, 3), swivel (..., 4, 3) disagree"
            )

    @cached_property
    def grot(self) -> Array:
        """``(..., J, 4)`` world orientations as quaternions (x, y, z, w)."""
        return vec.quat_of_mat(self.rot_m)

    def take(self, index: Index | slice) -> Posed:
        """The poses at ``index`` along the axis just before the joints (frames)."""
        return Posed(
            self.gpos_m[..., index, :, :],
            self.rot_m[..., index, :, :, :],
            self.swivel[..., index, :, :],
        )


def _offsets(bone: Array) -> Array:
    """``(..., J, 3)`` every bone's rest offset in its parent's frame."""
    return bd.rest_dirs() * bone[..., None]


def _rigid(gpos: Array, rot: Array, joints: Index, off: Array) -> None:
    par = bd.parents()[joints]
    gpos[..., joints, :] = gpos[..., par, :] + vec.apply(rot[..., par, :, :], off[..., joints, :])


def _feet(ankle: Array, rot: Array, off: Array, feet: FootTargets) -> Array:
    """Ankles moved so the balls of the feet are where ``feet`` says, above the floor."""
    off_tb = vec.apply(rot[..., bd.FEET, :, :], off[..., bd.TOE_BASES, :])
    tip_y = vec.apply(rot[..., bd.TOE_BASES, 1:2, :], off[..., bd.TOE_TIPS, :])[..., 0]
    floor_y = FLOOR_CLEARANCE_M - np.minimum(tip_y, 0.0)
    free = ankle + off_tb
    w = feet.weight[..., None]
    tb = w * feet.pos_m + (1.0 - w) * free
    tb[..., 1] = np.maximum(w[..., 0] * floor_y + (1.0 - w[..., 0]) * free[..., 1], floor_y)
    # A foot pitched toes-up stands on its heel: the ankle no lower than on a flat foot.
    heel_y = FLOOR_CLEARANCE_M - off[..., bd.TOE_BASES, 1] + off_tb[..., 1]
    tb[..., 1] = np.maximum(tb[..., 1], heel_y)
    return tb - off_tb


def _pelvis_drop(hips: Array, ankles: Array, leg_m: Array) -> Array:
    """``(...)`` how far the pelvis must come down for both legs to reach their ankles."""
    v = ankles - hips
    r = limb.MAX_STRETCH * leg_m[..., None]
    n2 = vec.dot(v, v)
    disc = v[..., 1] ** 2 - n2 + r * r
    drop = -v[..., 1] - np.sqrt(np.maximum(disc, 0.0))
    return np.maximum(np.max(np.where(n2 > r * r, drop, 0.0), axis=-1), 0.0)


#: Which spine level's accumulated swing each joint Spine..RightFist takes (the
#: last one for everything above the spine).
_SWUNG = np.arange(1, 16)
_SWUNG_LEVEL = np.minimum(np.arange(15), 2)


def _spine(rep: Rep, body: Body, gpos: Array, rot: Array) -> None:
    """Spine1, Spine2, Neck from the spline resampled at this body's bone fractions;
    each level swung by the shortest arc, the swing carried up the chain."""
    w = spline.resampling(rep.spine_u, body.spine_m())
    pts = w @ rep.spine_n
    target = vec.apply(rot[..., :1, :, :], vec.unit(pts[..., 2:, :] - pts[..., 1:-1, :]))
    cur = vec.apply(rot[..., bd.SPINE[1:4], :, :], bd.rest_dirs()[bd.SPINE[2:]])
    cum = vec.mat_between(cur[..., 0, :], target[..., 0, :])
    levels = [cum]
    for k in (1, 2):
        cum = vec.mat_between(vec.apply(cum, cur[..., k, :]), target[..., k, :]) @ cum
        levels.append(cum)
    swing = np.stack(levels, axis=-3)[..., _SWUNG_LEVEL, :, :]
    rot[..., _SWUNG, :, :] = swing @ rot[..., _SWUNG, :, :]
    steps = target * body.bone_m[..., bd.SPINE[2:], None]
    gpos[..., bd.SPINE[2:], :] = gpos[..., bd.SPINE[1:2], :] + np.cumsum(steps, axis=-2)


def _limbs(rep: Rep, body: Body, gpos: Array, rot: Array, ankles: Array) -> Array:
    """Wrists from l_i, ankles as given, then elbows and knees; returns the swivels."""
    a_m, b_m = body.limb_m()
    frames = rot[..., bd.LIMB_FRAME, :, :]
    root = gpos[..., bd.LIMB_ROOT, :]
    wrists = (
        root[..., :2, :]
        + vec.apply(frames[..., :2, :, :], rep.limb_l[..., :2, :]) * ((a_m + b_m)[..., :2, None])
    )
    ends, _ = limb.reach(root, np.concatenate((wrists, ankles), axis=-2), a_m, b_m)
    swivel = limb.swivel_dir(vec.unit(ends - root), rep.limb_alpha, swivel_refs_mat(frames))
    gpos[..., bd.LIMB_END, :] = ends
    gpos[..., bd.LIMB_MID, :] = limb.middle(root, ends, swivel, a_m, b_m)
    return swivel


_SWING = np.concatenate((bd.LIMB_ROOT, bd.LIMB_MID))
_SWING_CHILD = np.concatenate((bd.LIMB_MID, bd.LIMB_END))


#: The two segments of each limb alone (root, middle) and their children.
_SWING_ONE = [(_SWING[[k, k + 4]], _SWING_CHILD[[k, k + 4]]) for k in range(4)]


def swing_limbs(gpos: Array, rot: Array, limb_index: int | None = None) -> None:
    """Upper arms, forearms, thighs and shins (of limb ``limb_index``, default all)
    turned onto their new directions; the segments are independent, so one swing
    turns them all."""
    j, child = (_SWING, _SWING_CHILD) if limb_index is None else _SWING_ONE[limb_index]
    cur = vec.apply(rot[..., j, :, :], bd.rest_dirs()[child])
    corr = vec.mat_between(cur, gpos[..., child, :] - gpos[..., j, :])
    rot[..., j, :, :] = corr @ rot[..., j, :, :]


_DISTAL = np.concatenate((bd.FISTS, bd.TOE_BASES))


def decode(rep: Rep, body: Body, feet: FootTargets | None = None) -> Posed:
    """Poses of ``rep`` on ``body`` (leading shapes broadcast), feet fixed to ``feet``."""
    shape = np.broadcast_shapes(rep.shape, body.shape)
    rot = np.array(np.broadcast_to(rep.rot_mat, (*shape, bd.J, 3, 3)))
    off = _offsets(body.bone_m)
    gpos = np.zeros((*shape, bd.J, 3))
    leg_m = body.leg_m()
    gpos[..., 0, :] = rep.root_n * leg_m[..., None]
    _rigid(gpos, rot, bd.RIGID_ROOTS[2:], off)
    hips = gpos[..., bd.RIGID_ROOTS[2:], :]
    ankles = hips + vec.apply(rot[..., :1, :, :], rep.limb_l[..., 2:, :]) * leg_m[..., None, None]
    if feet is not None:
        ankles = _feet(ankles, rot, off, feet)
    drop = _pelvis_drop(hips, ankles, np.broadcast_to(leg_m, shape))
    gpos[..., 0, 1] -= drop
    _rigid(gpos, rot, bd.SPINE[1:2], off)
    _spine(rep, body, gpos, rot)
    _rigid(gpos, rot, bd.RIGID_UPPER, off)
    _rigid(gpos, rot, bd.RIGID_ROOTS, off)
    swivel = _limbs(rep, body, gpos, rot, ankles)
    _rigid(gpos, rot, _DISTAL, off)
    _rigid(gpos, rot, bd.TOE_TIPS, off)
    swing_limbs(gpos, rot)
    return Posed(gpos, rot, swivel)


def local(posed: Posed, body: Body) -> tuple[Array, Array]:
    """Local rotations and translations ``(..., J, 4)``, ``(..., J, 3)`` for a BVH on ``body``."""
    rot = posed.rot_m
    lmat = rot.copy()
    par = bd.parents()[1:]
    lmat[..., 1:, :, :] = np.swapaxes(rot[..., par, :, :], -1, -2) @ rot[..., 1:, :, :]
    lpos = np.array(np.broadcast_to(body.offsets_m(), posed.gpos_m.shape))
    lpos[..., 0, :] = posed.gpos_m[..., 0, :]
    return vec.quat_of_mat(lmat), lpos
