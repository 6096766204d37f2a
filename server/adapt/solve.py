"""Constraint solving on q_scaled (paper 3.3.2, figure 10), vectorised over frames
and characters.

The strike point (fist or toe tip) must reach a target. When the limb alone can
reach it, only l_i changes (the end is set directly, the swivel carried along, so
alpha_i and the style are kept). Otherwise a CCD-like iteration: the limb is
stretched towards the target, then the inner part (the clavicle for punches, the
pelvis about the support hip for kicks) and the outer part (the trunk about the
abdomen, or the whole body leaning about the support ankle) each turn to align
the pivot->strike point with pivot->target, within a joint limit, distal first,
until within tolerance or the iteration cap. Only the two accumulated rotations
are iterated; the skeleton is moved once at the end. The support foot is never
in a moving set, so it stays planted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from server.adapt import body as bd
from server.adapt import limb, vec
from server.adapt.body import Body
from server.adapt.decode import Posed, swing_limbs

Array = NDArray[np.float64]
Index = NDArray[np.int64]
ORDERS = ("punch-left", "punch-right", "kick-left", "kick-right")
TOLERANCE_M = 5e-4
REACHED_M = 0.01  # the hit criterion
MAX_ITERATIONS = 40
#: Stop once no pose gains this much in an iteration (an unreachable one sits at its limits).
STALL_M = 2e-5
_ALL = np.arange(bd.J)


@dataclass(frozen=True)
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


def _state(p: Posed, c: Chain, qi: Array, qo: Array) -> tuple[Array, Array, Array]:
    """Inner pivot, limb root and end->strike offset under the part rotations."""
    g = p.gpos_m
    p0, p1 = g[..., c.outer[0], :], g[..., c.inner[0], :]
    end, root = g[..., bd.LIMB_END[c.limb], :], g[..., bd.LIMB_ROOT[c.limb], :]
    pivot = p0 + vec.rotate(qo, p1 - p0)
    both = vec.qmul(qo, qi)
    return pivot, pivot + vec.rotate(both, root - p1), vec.rotate(both, g[..., c.effector, :] - end)


def _align(pivot: Array, have: Array, want: Array) -> Array:
    return vec.between(have - pivot, want - pivot)


def _iterate(p: Posed, body: Body, c: Chain, target: Array) -> tuple[Array, Array]:
    """The inner and outer part rotations (world, about their rest pivots)."""
    a_m, b_m = (x[..., c.limb] for x in body.limb_m())
    shape = target.shape[:-1]
    qi = np.zeros((*shape, 4))
    qi[..., 3] = 1.0
    qo = qi.copy()
    p0 = np.broadcast_to(p.gpos_m[..., c.outer[0], :], target.shape)
    before = np.full(shape, np.inf)
    for _ in range(MAX_ITERATIONS):
        pivot, root, h = _state(p, c, qi, qo)
        end, _ = limb.reach(root, target - h, a_m, b_m)
        strike = end + h
        res = vec.norm(strike - target)
        if np.all((res < TOLERANCE_M) | (before - res < STALL_M)):
            break
        before = res
        dq = _align(pivot, strike, target)
        qinv = qo * np.array([-1.0, -1, -1, 1])
        qi = vec.clamp_angle(vec.qmul(vec.qmul(vec.qmul(qinv, dq), qo), qi), c.inner[2])
        pivot, root, h = _state(p, c, qi, qo)
        end, _ = limb.reach(root, target - h, a_m, b_m)
        qo = vec.clamp_angle(vec.qmul(_align(p0, end + h, target), qo), c.outer[2])
    return qi, qo


def _turn(g: Array, r: Array, joints: Index, pivot: Array, q: Array) -> None:
    q1, p1 = q[..., None, :], pivot[..., None, :]
    g[..., joints, :] = p1 + vec.rotate(q1, g[..., joints, :] - p1)
    r[..., joints, :] = vec.qmul(q1, r[..., joints, :])


def _apply(p: Posed, body: Body, c: Chain, target: Array, qi: Array, qo: Array) -> Posed:
    g, r = p.gpos_m.copy(), p.grot.copy()
    k = c.limb
    _turn(g, r, c.outer[1], g[..., c.outer[0], :].copy(), qo)
    world_qi = vec.qmul(vec.qmul(qo, qi), qo * np.array([-1.0, -1, -1, 1]))
    _turn(g, r, c.inner[1], g[..., c.inner[0], :].copy(), world_qi)
    root, old_end = g[..., bd.LIMB_ROOT[k], :], g[..., bd.LIMB_END[k], :].copy()
    h = g[..., c.effector, :] - old_end
    a_m, b_m = (x[..., k] for x in body.limb_m())
    end, _ = limb.reach(root, target - h, a_m, b_m)
    swivel = p.swivel.copy()
    turned = vec.rotate(vec.qmul(qo, qi), p.swivel[..., k, :])
    swivel[..., k, :] = limb.carry_swivel(turned, old_end - root, end - root)
    g[..., c.distal, :] += (end - old_end)[..., None, :]
    g[..., bd.LIMB_MID[k], :] = limb.middle(root, end, swivel[..., k, :], a_m, b_m)
    swing_limbs(g, r)
    return Posed(g, r, swivel)


def solve(p: Posed, body: Body, order: str, target_m: Array) -> Solved:
    """Bring the strike point of ``order`` to ``target_m`` (``(..., 3)``, broadcast with
    the poses) in every pose of ``p`` on ``body``."""
    c = chain(order)
    target = np.array(np.broadcast_to(target_m, (*p.gpos_m.shape[:-2], 3)), dtype=np.float64)
    qi, qo = _iterate(p, body, c, target)
    out = _apply(p, body, c, target, qi, qo)
    res = vec.norm(out.gpos_m[..., c.effector, :] - target)
    parts = 1 + (vec.angle_of(qi) > 1e-9).astype(np.int64) + (vec.angle_of(qo) > 1e-9)
    return Solved(out, res, res < REACHED_M, parts.astype(np.int64))


def displacement_weights(n_frames: int, start: int, contact: int, end: int) -> Array:
    """``(F,)`` weight of d(t_c) at each frame: 0 before ``start``, a minimum-jerk ramp
    to 1 at ``contact`` (neither a jerk at the start nor a lag at contact), back to 0
    at ``end`` (the strike returns to the captured recovery)."""
    t = np.arange(n_frames, dtype=np.float64)
    rise = vec.smoothstep5((t - start) / max(contact - start, 1))
    fall = vec.smoothstep5((end - t) / max(end - contact, 1))
    return np.where(t <= contact, rise, fall)
