"""Constraint solving on q_scaled (paper 3.3.2, figure 10), vectorised over frames
and characters.

The strike point (fist or toe tip) must reach a target. When the limb alone can
reach it, only l_i changes (the end is set directly, the swivel carried along, so
alpha_i and the style are kept). Otherwise figure 10's sweep, distal first: the
inner part (the clavicle for punches, the pelvis about the support hip for kicks)
turns about its pivot, then the outer part (the trunk about the abdomen, or the
whole body leaning about the support ankle), each within a joint limit, repeated
until the limb reaches or nothing improves.

Each step is solved in closed form rather than by a CCD alignment that creeps up
on the answer. The hand (or foot) rides rigidly on the turning part, so the limb
reaches the target exactly when the point ``limb root + (strike point - limb end)``
comes within the limb's reach of it; a turn about a pivot moves that point on a
sphere, and the smallest turn that brings it within reach (no twist, so the style
is kept) is a rotation in the plane of pivot->point and pivot->target whose angle
follows from the law of cosines. One sweep settles every reachable target; an
unreachable one ends with both parts at their limits, aimed at the target, after a
few sweeps. Only the two part rotations are solved; the skeleton is moved once at
the end, and the support foot is never in a moving set, so it stays planted.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from sparring.server.adapt import body as bd
from sparring.server.adapt import limb, vec
from sparring.server.adapt.body import Body
from sparring.server.adapt.decode import FLOOR_CLEARANCE_M, Posed, swing_limbs

Array = NDArray[np.float64]
Index = NDArray[np.int64]
ORDERS = ("punch-left", "punch-right", "kick-left", "kick-right")
REACHED_M = 0.01  # the hit criterion
#: Sweeps of figure 10 at most (reachable targets need one; unreachable ones stall
#: after two to four).
MAX_ITERATIONS = 8
#: The parts aim this far inside the limb's reach, so the limb then meets the
#: target exactly despite rounding.
MARGIN_M = 1e-4
#: Stop once no pose gains this much in a sweep (an unreachable one sits at its
#: limits; a tighter stall only moves its residual by hundredths of a millimetre).
STALL_M = 1e-4
_ALL = np.arange(bd.J)


@dataclass(frozen=True, eq=False)
class Chain:
    """What moves for one order: limb ``k`` (0..3 = la, ra, ll, rl), its strike point,
    the rigid distal joints, and the inner/outer parts (pivot, moved joints, limit)."""

    limb: int
    effector: int
    distal: Index
    inner: tuple[int, Index, float]
    outer: tuple[int, Index, float]


def _but(*excluded: int) -> Index:
    return np.setdiff1d(_ALL, np.array(excluded))


@cache
def chain(order: str) -> Chain:
    """The solving chain of ``order`` (``kick-left``...; ValueError if unknown)."""
    if order not in ORDERS:
        raise ValueError(f"unknown order {order!r} (orders: {', '.join(ORDERS)})")
    k = ORDERS.index(order)
    if k < 2:
        clav = int(bd.RIGID_UPPER[1 + k])
        return Chain(
            k,
            int(bd.FISTS[k]),
            np.array([bd.LIMB_END[k], bd.FISTS[k]]),
            (clav, np.arange(clav, clav + 5), np.deg2rad(25.0)),
            (int(bd.SPINE[1]), np.arange(1, 16), np.deg2rad(40.0)),
        )
    s, o = k - 2, 3 - k  # kicking side, support side
    sup_leg = np.arange(int(bd.LIMB_ROOT[2 + o]), int(bd.LIMB_ROOT[2 + o]) + 5)
    return Chain(
        k,
        int(bd.TOE_TIPS[s]),
        np.array([bd.LIMB_END[k], bd.TOE_BASES[s], bd.TOE_TIPS[s]]),
        (int(sup_leg[0]), _but(*sup_leg), np.deg2rad(35.0)),
        (int(sup_leg[2]), _but(*sup_leg[2:]), np.deg2rad(20.0)),
    )


@dataclass(frozen=True, eq=False)
class Solved:
    """Solved poses, and per pose the residual (m), whether it is reached, and how many
    body parts were used (1 = limb only, 2 = + inner part, 3 = + outer part)."""

    posed: Posed
    residual_m: Array
    reachable: NDArray[np.bool_]
    parts: NDArray[np.int64]


def _swing(
    v: Array, t: Array, radius: Array, limit: float, active: NDArray[np.bool_]
) -> tuple[Array, Array]:
    """The smallest rotation (matrix, and its angle) about the origin bringing point
    ``v`` within ``radius`` of point ``t``, the angle clamped to ``limit``; identity
    where ``active`` is false or ``v`` and ``t`` are parallel (aligned: turning cannot
    help; opposite: no plane to turn in, a target straight behind the pivot, which
    the strikes never meet)."""
    w = vec.cross(v, t)
    sin_vt, cos_vt = vec.norm(w), vec.dot(v, t)  # |v||t| sin, cos of their angle
    vv, tt = vec.dot(v, v), vec.dot(t, t)
    vt = np.sqrt(vv * tt)
    phi = np.arctan2(sin_vt, cos_vt)
    # |R v - t|^2 = vv + tt - 2 vt cos(phi - theta) = radius^2 at the smallest theta;
    # beyond reach (c > 1), turning the whole way (theta = phi) comes closest.
    c = (vv + tt - radius * radius) / np.maximum(2.0 * vt, 1e-18)
    turn = phi - np.arccos(np.maximum(np.minimum(c, 1.0), -1.0))
    theta = np.minimum(np.maximum(turn, 0.0), limit)
    theta = np.where(active & (sin_vt > 1e-15), theta, 0.0)
    return vec.mat_axis_angle(w / np.maximum(sin_vt, 1e-300)[..., None], theta), theta


def _iterate(p: Posed, body: Body, c: Chain, target: Array) -> tuple[Array, Array, Array, Array]:
    """The inner and outer part rotations (world matrices, about their rest pivots)
    and their angles.

    ``v`` is the inner pivot -> (limb root + hand) vector, which the inner rotation
    ``m_i`` turns; ``s = p1 - p0 + m_i v`` is what the outer rotation ``m_o`` turns
    about ``p0``. The limb reaches when ``|target - p0 - m_o s| <= reach``.
    """
    g = p.gpos_m
    a_m, b_m = (x[..., c.limb] for x in body.limb_m())
    radius = limb.MAX_STRETCH * (a_m + b_m) - MARGIN_M
    p0, p1 = g[..., c.outer[0], :], g[..., c.inner[0], :]
    hand = g[..., c.effector, :] - g[..., bd.LIMB_END[c.limb], :]
    v = g[..., bd.LIMB_ROOT[c.limb], :] + hand - p1
    d10, t_o = p1 - p0, target - p0
    need = vec.norm(t_o - d10 - v) > radius + MARGIN_M  # beyond the limb alone
    m_o = m_i = np.broadcast_to(np.eye(3), (*target.shape, 3))
    th_o = th_i = np.zeros(target.shape[:-1])
    if not np.any(need):
        return m_i, m_o, th_i, th_o
    before = np.full(target.shape[:-1], np.inf)
    for _ in range(MAX_ITERATIONS):
        m_i, th_i = _swing(v, vec.apply_t(m_o, t_o) - d10, radius, c.inner[2], need)
        s = d10 + vec.apply(m_i, v)
        short = need & (vec.norm(t_o - s) > radius + 0.5 * MARGIN_M)
        m_o, th_o = _swing(s, t_o, radius, c.outer[2], short)
        gap = vec.norm(t_o - vec.apply(m_o, s)) - radius
        if np.all((gap <= 0.5 * MARGIN_M) | (before - gap < STALL_M)):
            break
        before = gap
    return m_i, m_o, th_i, th_o


@cache
def _sets(c: Chain) -> tuple[Index, Index]:
    """The joints both parts move (inner) and those only the outer part moves."""
    return c.inner[1], np.setdiff1d(c.outer[1], c.inner[1])


def _turn(g: Array, r: Array, joints: Index, pivot: Array, to: Array, m: Array) -> None:
    """Joints ``pivot + m (x - pivot)`` moved to ``to``, their orientations turned by ``m``."""
    m1 = m[..., None, :, :]
    g[..., joints, :] = to[..., None, :] + vec.apply(m1, g[..., joints, :] - pivot[..., None, :])
    r[..., joints, :, :] = m1 @ r[..., joints, :, :]


def above_floor(g: Array, c: Chain, target: Array) -> Array:
    """``target`` raised where reaching it would take a joint of the hand or foot (which
    moves rigidly with the strike point) under ``FLOOR_CLEARANCE_M``: the floor
    constraint of the limb the solver moves (the rest of the body only turns about
    pivots above its planted foot)."""
    lowest = g[..., c.distal, 1].min(axis=-1) - g[..., c.effector, 1]
    out = target.copy()
    out[..., 1] = np.maximum(target[..., 1], FLOOR_CLEARANCE_M - lowest)
    return out


def _apply(p: Posed, body: Body, c: Chain, target: Array, m_i: Array | None, m_o: Array) -> Posed:
    g, r = p.gpos_m.copy(), p.rot_m.copy()
    k = c.limb
    swivel = p.swivel.copy()
    if m_i is not None:
        both_set, outer_only = _sets(c)
        p0, p1 = p.gpos_m[..., c.outer[0], :], p.gpos_m[..., c.inner[0], :]
        both = m_o @ m_i
        _turn(g, r, outer_only, p0, p0, m_o)
        _turn(g, r, both_set, p1, p0 + vec.apply(m_o, p1 - p0), both)
        swivel[..., k, :] = vec.apply(both, p.swivel[..., k, :])
    root, old_end = g[..., bd.LIMB_ROOT[k], :], g[..., bd.LIMB_END[k], :].copy()
    h = g[..., c.effector, :] - old_end
    a_m, b_m = (x[..., k] for x in body.limb_m())
    end, _ = limb.reach(root, above_floor(g, c, target) - h, a_m, b_m)
    swivel[..., k, :] = limb.carry_swivel(swivel[..., k, :], old_end - root, end - root)
    g[..., c.distal, :] += (end - old_end)[..., None, :]
    g[..., bd.LIMB_MID[k], :] = limb.middle(root, end, swivel[..., k, :], a_m, b_m)
    swing_limbs(g, r, k)
    return Posed(g, r, swivel)


def _paced(m: Array, th: Array, phase: Array, at: int) -> tuple[Array, Array]:
    """The part rotation of pose ``at`` (``m`` ``(..., F, 3, 3)``) applied to every pose as
    the fraction ``phase`` ``(F,)`` of it: one smooth turn over the strike, not a turn per
    frame that only starts when the limb alone falls short (a pelvis snapping 15 cm in
    the three frames before a kick's contact)."""
    rotvec = Rotation.from_matrix(m[..., at, :, :].reshape(-1, 3, 3)).as_rotvec()
    rotvec = rotvec.reshape((*m.shape[:-3], 1, 3)) * phase[:, None]
    mats = Rotation.from_rotvec(rotvec.reshape(-1, 3)).as_matrix().reshape(m.shape)
    return mats, th[..., at : at + 1] * phase


def solve(
    p: Posed,
    body: Body,
    order: str,
    target_m: Array,
    phase: Array | None = None,
    at: int | None = None,
) -> Solved:
    """Bring the strike point of ``order`` to ``target_m`` (``(..., 3)``, broadcast with
    the poses) in every pose of ``p`` on ``body``.

    With ``phase`` ``(F,)`` (the d(t) weights of the poses) and ``at`` (the contact pose),
    the trunk and pelvis turn solved for the contact pose is spread over the poses by
    ``phase``; only the limb is solved per pose (it meets its target wherever it can)."""
    c = chain(order)
    target = np.array(np.broadcast_to(target_m, (*p.gpos_m.shape[:-2], 3)), dtype=np.float64)
    m_i, m_o, th_i, th_o = _iterate(p, body, c, target)
    if phase is not None and at is not None:
        ph = np.asarray(phase, dtype=np.float64)
        (m_i, th_i), (m_o, th_o) = _paced(m_i, th_i, ph, at), _paced(m_o, th_o, ph, at)
    turned = bool(np.any(th_i > 0.0) or np.any(th_o > 0.0))
    out = _apply(p, body, c, target, m_i if turned else None, m_o)
    res = vec.norm(out.gpos_m[..., c.effector, :] - target)
    parts = 1 + (th_i > 1e-9).astype(np.int64) + (th_o > 1e-9)
    return Solved(out, res, res < REACHED_M, parts.astype(np.int64))


def displacement_weights(n_frames: int, start: int, contact: int, end: int) -> Array:
    """``(F,)`` weight of d(t_c) at each frame: 0 before ``start``, a minimum-jerk ramp
    to 1 at ``contact`` (neither a jerk at the start nor a lag at contact), back to 0
    at ``end`` (the strike returns to the captured recovery)."""
    t = np.arange(n_frames, dtype=np.float64)
    rise = vec.smoothstep5((t - start) / max(contact - start, 1))
    fall = vec.smoothstep5((end - t) / max(end - contact, 1))
    return np.where(t <= contact, rise, fall)
