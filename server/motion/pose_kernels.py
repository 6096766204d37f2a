"""One pose's hot steps, compiled: a clip sampled between frames, and its legs on the feet.

Glossary
--------
- quaternions are x, y, z, w (as scipy); ``lrot``/``grot`` local/global rotations;
  positions in metres. Arguments and results are those of ``motion.quat.slerp`` and
  ``motion.legs``, which stay the references: vectorised numpy, the same arithmetic step
  for step.
- ``LegIndex``: a skeleton's joint indices the legs use (hip, knee, ankle, ball, toe tip).

Why compiled: called on one pose, each numpy call costs a microsecond or more on arrays of
two legs or one skeleton's joints, and a fighter's tick made about four hundred of them
(about 1 ms, 90 % of it in the footing). Here each step is one compiled call over scalars
(numba), about twenty times faster; ``tests/motion/test_pose_kernels.py`` holds these to
the references to 1e-12. numba compiles on first call and caches the machine code beside
this file (seconds once, milliseconds after), so the server warms it before its first
tick. All of it is one file because numba's cache does not notice a change in a compiled
function of another file that these call.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import ik
from sparring.server.motion.legs import FOOT_FORWARD, KNEE_REST_POLE, leg_joints, toe_tips
from sparring.server.motion.skeleton import Skeleton

Array = NDArray[np.float64]
_jit = numba.njit(cache=True, fastmath=False, nogil=True)


@dataclass(frozen=True, eq=False)
class LegIndex:
    """``legs``: ``(2, 4)`` hip, knee, ankle, ball per side; ``tips``: ``(2,)`` toe tips."""

    parents: NDArray[np.int64]
    offsets_m: Array
    legs: NDArray[np.int64]
    tips: NDArray[np.int64]


_INDEX: weakref.WeakKeyDictionary[Skeleton, LegIndex] = weakref.WeakKeyDictionary()


def leg_index(skel: Skeleton) -> LegIndex:
    """The skeleton's ``LegIndex`` (computed once per skeleton)."""
    got = _INDEX.get(skel)
    if got is None:
        offsets = np.ascontiguousarray(skel.offsets_m, dtype=np.float64)
        parents = np.asarray(skel.parents, dtype=np.int64)
        got = LegIndex(parents, offsets, leg_joints(skel), toe_tips(skel))
        _INDEX[skel] = got
    return got


# -- scalar quaternion and vector steps (as motion.quat, one at a time) ----------------


@_jit
def _cross(a: Array, b: Array) -> Array:
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])  # fmt: skip


@_jit
def _mul(a: Array, b: Array) -> Array:
    ax, ay, az, aw = a[0], a[1], a[2], a[3]
    bx, by, bz, bw = b[0], b[1], b[2], b[3]
    return np.array(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ]
    )


@_jit
def _inv(q: Array) -> Array:
    return np.array([-q[0], -q[1], -q[2], q[3]])


@_jit
def _apply(q: Array, v: Array) -> Array:
    u = q[:3]
    t = 2.0 * _cross(u, v)
    return v + q[3] * t + _cross(u, t)


@_jit
def _normalize(q: Array) -> Array:
    return q / np.sqrt(np.sum(q * q))


@_jit
def _unit(v: Array, tiny: float) -> tuple[Array, float]:
    n = np.sqrt(np.sum(v * v))
    return v / max(n, tiny), n


@_jit
def _axis_angle(axis: Array, angle: float) -> Array:
    s, c = np.sin(0.5 * angle), np.cos(0.5 * angle)
    return np.array([axis[0] * s, axis[1] * s, axis[2] * s, c])


@_jit
def _between(u: Array, v: Array) -> Array:
    un, _ = _unit(u, 1e-300)
    vn, _ = _unit(v, 1e-300)
    w = 1.0 + float(np.sum(un * vn))
    axis = _cross(un, vn)
    if w < 1e-9:  # opposite: a half-turn about a perpendicular
        helper = np.array([1.0, 0.0, 0.0]) if abs(un[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        perp = _cross(un, helper)
        axis, w = perp / np.sqrt(np.sum(perp * perp)), 0.0
    return _normalize(np.array([axis[0], axis[1], axis[2], w]))


@_jit
def _slerp(a: Array, b: Array, t: float) -> Array:
    dot = np.sum(a * b)
    if dot < 0.0:
        b, dot = -b, -dot
    theta = np.arccos(min(max(dot, -1.0), 1.0))
    s = np.sin(theta)
    if s < 1e-6:
        wa, wb = 1.0 - t, t
    else:
        wa, wb = np.sin((1.0 - t) * theta) / s, np.sin(t * theta) / s
    return _normalize(wa * a + wb * b)


@_jit
def slerp_rows(a: Array, b: Array, t: float) -> Array:
    """``(J, 4)``: each row of ``a`` ``(J, 4)`` towards ``b``'s at ``t``, as ``quat.slerp``."""
    out = np.empty_like(a)
    for j in range(a.shape[0]):
        out[j] = _slerp(a[j], b[j], t)
    return out


# -- forward kinematics ----------------------------------------------------------------


@_jit
def forward(
    parents: NDArray[np.int64], offsets_m: Array, root_m: Array, lrot: Array
) -> tuple[Array, Array]:
    """``(grot (J, 4), gpos (J, 3))`` of one pose (joints parents first), as ``legs.forward``."""
    n = lrot.shape[0]
    grot, gpos = np.empty((n, 4)), np.empty((n, 3))
    grot[0], gpos[0] = lrot[0], root_m
    for j in range(1, n):
        p = parents[j]
        grot[j] = _mul(grot[p], lrot[j])
        gpos[j] = gpos[p] + _apply(grot[p], offsets_m[j])
    return grot, gpos


@_jit
def refresh_legs(
    parents: NDArray[np.int64],
    offsets_m: Array,
    legs: NDArray[np.int64],
    tips: NDArray[np.int64],
    grot: Array,
    gpos: Array,
    lrot: Array,
) -> tuple[Array, Array]:
    """``forward`` redone for the legs only (hip to toe tip), as ``legs.refresh_legs``."""
    grot, gpos = grot.copy(), gpos.copy()
    for k in range(5):
        for side in range(2):
            j = legs[side, k] if k < 4 else tips[side]
            p = parents[j]
            gpos[j] = gpos[p] + _apply(grot[p], offsets_m[j])
            grot[j] = _mul(grot[p], lrot[j])
    return grot, gpos


# -- two-bone IK (as motion.ik.solve and bone_rotations, one chain) --------------------

_MARGIN = ik.DEFAULT_MARGIN
_TINY = 1e-12


@_jit
def _any_perpendicular(e: Array) -> Array:
    helper = np.array([0.0, 1.0, 0.0]) if abs(e[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    return _unit(_cross(e, helper), _TINY)[0]


@_jit
def _bend_direction(e: Array, pole: Array) -> Array:
    perp = pole - np.sum(pole * e) * e
    unit, n = _unit(perp - np.sum(perp * e) * e, _TINY)  # projected twice, as ik.bend_direction
    return unit if n > 1e-7 * max(np.sqrt(np.sum(pole * pole)), 1.0) else _any_perpendicular(e)


@_jit
def _solve(root: Array, target: Array, l1: float, l2: float, pole: Array) -> tuple[Array, Array]:
    """``(mid, end)`` of the chain, as ``ik.solve`` with the default margin."""
    e, dist = _unit(target - root, _TINY)
    if not dist > 1e-9:
        e = _unit(pole, _TINY)[0]
    if not np.sqrt(np.sum(e * e)) > 0.5:
        e = np.array([0.0, -1.0, 0.0])
    hi = (l1 + l2) * (1.0 - _MARGIN)
    lo = min(abs(l1 - l2) + _MARGIN * (l1 + l2), hi)
    d = min(max(dist, lo), hi)
    along = (l1 * l1 - l2 * l2 + d * d) / (2.0 * d)
    across = np.sqrt(max(l1 * l1 - along * along, 0.0))
    mid = root + along * e + across * _bend_direction(e, pole)
    return mid, root + d * e


@_jit
def _bone_rotations(
    parent: Array,
    upper_off: Array,
    lower_off: Array,
    rest_pole: Array,
    root: Array,
    mid: Array,
    end: Array,
) -> tuple[Array, Array]:
    u0, v0 = _unit(upper_off, _TINY)[0], _unit(lower_off, _TINY)[0]
    n1, n2 = _unit(mid - root, _TINY)[0], _unit(end - mid, _TINY)[0]
    upper = _between(u0, n1)
    pole_now = _bend_direction(n1, _apply(upper, rest_pole))
    lean = -(n2 - np.sum(n2 * n1) * n1)
    bulge = _unit(lean, _TINY)[0] if np.sqrt(np.sum(lean * lean)) > 1e-9 else pole_now
    sin, cos = np.sum(n1 * _cross(pole_now, bulge)), np.sum(pole_now * bulge)
    upper = _mul(_axis_angle(n1, np.arctan2(sin, cos)), upper)
    lower_world = _mul(_between(_apply(upper, v0), n2), upper)
    return _normalize(_mul(_inv(parent), upper)), _normalize(_mul(_inv(upper), lower_world))


# -- the legs on their feet, the toes off the floor ------------------------------------


@_jit
def _pole(gpos: Array, hip: int, knee: int, ankle: int, foot: Array) -> Array:
    axis = gpos[ankle] - gpos[hip]
    axis = axis / max(np.sqrt(np.sum(axis * axis)), 1e-12)
    rel = gpos[knee] - gpos[hip]
    off = rel - np.sum(rel * axis) * axis
    return off if np.sqrt(np.sum(off * off)) > 1e-3 else _apply(foot, FOOT_FORWARD)


@_jit
def place(
    parents: NDArray[np.int64],
    offsets_m: Array,
    legs: NDArray[np.int64],
    lrot: Array,
    ball_m: Array,
    foot_grot: Array,
    weight: Array,
    grot: Array,
    gpos: Array,
) -> Array:
    """``lrot`` with both legs moved towards balls of the feet ``ball_m`` ``(2, 3)`` turned
    ``foot_grot`` ``(2, 4)``: ``legs.place`` at ``legs.ankle_for_ball``'s ankles; ``grot``,
    ``gpos``: the pose's ``forward``."""
    out = lrot.copy()
    for side in range(2):
        hip, knee, ankle, ball = legs[side, 0], legs[side, 1], legs[side, 2], legs[side, 3]
        w = min(max(weight[side], 0.0), 1.0)
        if not w > 0.0:
            continue
        ankle_m = ball_m[side] - _apply(foot_grot[side], offsets_m[ball])
        target = gpos[ankle] + w * (ankle_m - gpos[ankle])
        foot = _slerp(grot[ankle], foot_grot[side], w)
        parent = grot[parents[hip]]
        upper = np.sqrt(np.sum(offsets_m[knee] ** 2))
        lower = np.sqrt(np.sum(offsets_m[ankle] ** 2))
        mid, end = _solve(gpos[hip], target, upper, lower, _pole(gpos, hip, knee, ankle, foot))
        thigh, shin = _bone_rotations(parent, offsets_m[knee], offsets_m[ankle],
                                      KNEE_REST_POLE, gpos[hip], mid, end)  # fmt: skip
        out[hip], out[knee] = thigh, shin
        out[ankle] = _mul(_inv(_mul(_mul(parent, thigh), shin)), foot)
    return out


@_jit
def clear_toes(
    parents: NDArray[np.int64],
    offsets_m: Array,
    legs: NDArray[np.int64],
    tips: NDArray[np.int64],
    lrot: Array,
    grot: Array,
    gpos: Array,
    floor_m: float,
) -> Array:
    """``lrot`` with each toe bent up at the ball so its tip is not under ``floor_m``, as
    ``legs.clear_toes``; ``grot``, ``gpos``: the pose's ``forward``."""
    out = lrot
    up = np.array([0.0, 1.0, 0.0])
    for k in range(2):  # small-angle steps: two leave under a millimetre
        if k:
            grot, gpos = refresh_legs(parents, offsets_m, legs, tips, grot, gpos, out)
        if not (floor_m - gpos[tips[0], 1] > 1e-4 or floor_m - gpos[tips[1], 1] > 1e-4):
            return out
        out = out.copy()
        for side in range(2):
            tip, ball = tips[side], legs[side, 3]
            toe = gpos[tip] - gpos[ball]
            lever = max(np.sqrt(np.sum(toe * toe)), 1e-3)
            angle = np.arcsin(min(max((floor_m - gpos[tip, 1]) / lever, 0.0), 1.0))
            axis = _cross(toe, up)
            axis = axis / max(np.sqrt(np.sum(axis * axis)), 1e-12)
            world = _mul(_axis_angle(axis, angle), grot[ball])
            out[ball] = _mul(_inv(grot[parents[ball]]), world)
    return out


@_jit
def hips_drop(
    offsets_m: Array,
    legs: NDArray[np.int64],
    gpos: Array,
    ball_m: Array,
    foot_grot: Array,
    weight: Array,
    reach_share: float,
    most_m: float,
) -> float:
    """How far (m, at most ``most_m``) to lower the hips so that each fully held foot's
    ankle (its ball ``ball_m`` ``(2, 3)`` less the foot's turned ball offset) is within
    ``reach_share`` of the leg's length of its hip; a foot not held (``weight`` < 1) keeps
    its ball above its height less the drop (``adapt.footing`` passes the floor room)."""
    drop = 0.0
    for side in range(2):
        if weight[side] < 1.0:
            continue
        hip, knee, ankle, ball = legs[side, 0], legs[side, 1], legs[side, 2], legs[side, 3]
        leg = np.sqrt(np.sum(offsets_m[knee] ** 2)) + np.sqrt(np.sum(offsets_m[ankle] ** 2))
        reach = reach_share * leg
        d = ball_m[side] - _apply(foot_grot[side], offsets_m[ball]) - gpos[hip]
        across = reach * reach - d[0] * d[0] - d[2] * d[2]
        need = -d[1] - np.sqrt(across) if across > 0.0 else most_m
        drop = max(drop, need)
    return min(drop, most_m)


def warm(skel: Skeleton) -> None:
    """Compile every kernel here (or load it from numba's cache), so the first tick does
    not: about 9 s where no cache is written yet, a fraction of a second after."""
    ix = leg_index(skel)
    rest = np.zeros((len(skel.names), 4))
    rest[:, 3] = 1.0
    slerp_rows(rest, rest, 0.5)
    grot, gpos = forward(ix.parents, ix.offsets_m, ix.offsets_m[0].copy(), rest)
    balls, feet = gpos[ix.legs[:, 3]], grot[ix.legs[:, 2]]
    lrot = place(ix.parents, ix.offsets_m, ix.legs, rest, balls, feet, np.ones(2), grot, gpos)
    grot, gpos = refresh_legs(ix.parents, ix.offsets_m, ix.legs, ix.tips, grot, gpos, lrot)
    clear_toes(ix.parents, ix.offsets_m, ix.legs, ix.tips, lrot, grot, gpos, 0.0)
    hips_drop(ix.offsets_m, ix.legs, gpos, balls, feet, np.ones(2), 0.985, 0.06)
