"""Analytic two-bone inverse kinematics (hip-knee-ankle, shoulder-elbow-wrist).

Pure and vectorised: every argument broadcasts over any leading axes (frames,
characters, ...); positions and lengths in metres, rotations as quaternions x,y,z,w.

Glossary
--------
- ``root``: the proximal joint (hip, shoulder); ``mid``: the hinge (knee, elbow);
  ``end``: the distal point (ankle, wrist or fist).
- ``pole``: a world direction the mid joint should bulge towards (the knee's
  "forward-out"); only its component perpendicular to root->target matters.
- ``reach``: the root-to-end distance, clamped to ``[|l1 - l2|, l1 + l2]`` shrunk by
  ``margin`` so the limb never locks straight (a straight limb has no defined bend
  plane and looks hyperextended) nor folds onto itself.

Two steps, usable separately: :func:`solve` places the mid joint and the reached end;
:func:`bone_rotations` turns those positions into the local rotations of the two
bones, the lower one a pure hinge about the bend-plane normal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sparring.server.motion import quat

Array = NDArray[np.float64]

#: Default fraction of full extension the reach is clamped to (0.1 % short of straight).
DEFAULT_MARGIN = 1e-3
_TINY = 1e-12


@dataclass(frozen=True, eq=False)
class Solution:
    """A solved two-bone chain, ``(..., 3)`` positions in metres.

    Attributes:
        mid_m: the mid joint (knee, elbow).
        end_m: where the end actually is (the target when reachable).
        residual_m: ``(...)`` distance from ``end_m`` to the target (0 when reached).
    """

    mid_m: Array
    end_m: Array
    residual_m: Array


def _unit(v: Array) -> tuple[Array, Array]:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, _TINY), n[..., 0]


def _any_perpendicular(e: Array) -> Array:
    helper = np.where(np.abs(e[..., 1:2]) < 0.9, [0.0, 1.0, 0.0], [1.0, 0.0, 0.0])
    return _unit(quat.cross(e, helper))[0]


def bend_direction(axis: ArrayLike, pole: ArrayLike) -> Array:
    """Unit ``(..., 3)``: ``pole`` made perpendicular to unit ``axis`` (any perpendicular
    direction where the pole is parallel to the axis or zero)."""
    e = np.asarray(axis, dtype=np.float64)
    p = np.asarray(pole, dtype=np.float64)
    perp = p - np.sum(p * e, axis=-1, keepdims=True) * e
    # A pole nearly along the axis leaves a tiny remainder made mostly of rounding, still
    # partly along the axis (a bone 1.6e-7 too long): projected again, and judged
    # against the pole's own length.
    perp = perp - np.sum(perp * e, axis=-1, keepdims=True) * e
    unit, n = _unit(perp)
    usable = n > 1e-7 * np.maximum(np.linalg.norm(p, axis=-1), 1.0)
    return np.where(usable[..., None], unit, _any_perpendicular(e))


def clamp_reach(
    distance_m: ArrayLike, upper_m: ArrayLike, lower_m: ArrayLike, margin: float = DEFAULT_MARGIN
) -> Array:
    """Reach ``(...)`` clamped inside ``[|l1-l2|, l1+l2]``, ``margin`` of full extension short."""
    l1 = np.asarray(upper_m, dtype=np.float64)
    l2 = np.asarray(lower_m, dtype=np.float64)
    hi = (l1 + l2) * (1.0 - margin)
    lo = np.minimum(np.abs(l1 - l2) + margin * (l1 + l2), hi)
    return np.clip(np.asarray(distance_m, dtype=np.float64), lo, hi)


def solve(
    root_m: ArrayLike,
    target_m: ArrayLike,
    upper_m: ArrayLike,
    lower_m: ArrayLike,
    pole: ArrayLike,
    *,
    margin: float = DEFAULT_MARGIN,
) -> Solution:
    """Place the mid joint of a two-bone chain whose end should reach ``target_m``.

    Args:
        root_m: ``(..., 3)`` proximal joint, metres.
        target_m: ``(..., 3)`` where the end should go, metres.
        upper_m, lower_m: ``(...)`` bone lengths root->mid and mid->end, metres (> 0).
        pole: ``(..., 3)`` direction the mid joint bulges towards (any length).
        margin: fraction of full extension kept in reserve (see :func:`clamp_reach`).

    Returns:
        A :class:`Solution`; ``|mid - root| == upper_m`` and ``|end - mid| == lower_m``
        always, ``end == target`` when the target is inside the clamped reach, else
        ``end`` is the closest point of the reachable shell on the root->target ray.
    """
    root = np.asarray(root_m, dtype=np.float64)
    target = np.asarray(target_m, dtype=np.float64)
    l1 = np.asarray(upper_m, dtype=np.float64)
    l2 = np.asarray(lower_m, dtype=np.float64)
    e, dist = _unit(target - root)
    # A target on the root has no direction: reach out along the pole instead.
    e = np.where((dist > 1e-9)[..., None], e, _unit(np.asarray(pole, dtype=np.float64))[0])
    e = np.where((np.linalg.norm(e, axis=-1) > 0.5)[..., None], e, [0.0, -1.0, 0.0])
    d = clamp_reach(dist, l1, l2, margin)
    along = (l1 * l1 - l2 * l2 + d * d) / (2.0 * d)
    across = np.sqrt(np.maximum(l1 * l1 - along * along, 0.0))
    bend = bend_direction(e, pole)
    mid = root + along[..., None] * e + across[..., None] * bend
    end = root + d[..., None] * e
    return Solution(mid, end, np.linalg.norm(target - end, axis=-1))


def _twist_to(q: Array, axis: Array, have: Array, want: Array) -> Array:
    """``q`` followed by the turn about unit ``axis`` taking ``have`` to ``want`` (both
    perpendicular to ``axis``); the signed angle is robust even for opposite vectors."""
    sin = np.sum(axis * quat.cross(have, want), axis=-1)
    cos = np.sum(have * want, axis=-1)
    return quat.mul(quat.from_axis_angle(axis, np.arctan2(sin, cos)), q)


def bone_rotations(
    parent_grot: ArrayLike,
    upper_offset_m: ArrayLike,
    lower_offset_m: ArrayLike,
    rest_pole: ArrayLike,
    root_m: ArrayLike,
    mid_m: ArrayLike,
    end_m: ArrayLike,
) -> tuple[Array, Array]:
    """Local rotations of the upper and lower bones that put the chain on given points.

    Args:
        parent_grot: ``(..., 4)`` world rotation of the upper joint's parent.
        upper_offset_m: ``(..., 3)`` rest offset of the mid joint in the upper joint's frame.
        lower_offset_m: ``(..., 3)`` rest offset of the end in the mid joint's frame.
        rest_pole: ``(..., 3)`` the bulge direction of the mid joint in the upper
            joint's rest frame (e.g. +Z, forward, for a knee on a T-pose).
        root_m, mid_m, end_m: ``(..., 3)`` world positions, e.g. from :func:`solve`.

    Returns:
        ``(upper_lrot, lower_lrot)``, ``(..., 4)`` each, relative to their parents. The
        upper bone's twist puts ``rest_pole`` in the bend plane on the bulge side; the
        lower rotation is a hinge about that plane's normal when the rest chain is
        straight (humanoid limbs are).
    """
    parent = np.asarray(parent_grot, dtype=np.float64)
    u0, _ = _unit(np.asarray(upper_offset_m, dtype=np.float64))
    v0, _ = _unit(np.asarray(lower_offset_m, dtype=np.float64))
    root, mid, end = (np.asarray(a, dtype=np.float64) for a in (root_m, mid_m, end_m))
    n1, _ = _unit(mid - root)
    n2, _ = _unit(end - mid)
    upper = quat.between(u0, n1)
    pole_now = bend_direction(n1, quat.apply(upper, np.asarray(rest_pole, dtype=np.float64)))
    # The mid bulges opposite to where the lower bone leans off the upper one's line;
    # a straight chain has no bend plane, so it keeps the twist it has.
    lean = -(n2 - np.sum(n2 * n1, axis=-1, keepdims=True) * n1)
    bent = (np.linalg.norm(lean, axis=-1) > 1e-9)[..., None]
    bulge = np.where(bent, _unit(lean)[0], pole_now)
    upper = _twist_to(upper, n1, pole_now, bulge)
    lower_world = quat.mul(quat.between(quat.apply(upper, v0), n2), upper)
    upper_l = quat.mul(quat.inv(parent), upper)
    lower_l = quat.mul(quat.inv(upper), lower_world)
    return quat.normalize(upper_l), quat.normalize(lower_l)


def chain_lengths(root_m: ArrayLike, mid_m: ArrayLike, end_m: ArrayLike) -> tuple[Array, Array]:
    """``(upper_m, lower_m)``, ``(...)`` each: bone lengths of a chain from its positions."""
    root, mid, end = (np.asarray(a, dtype=np.float64) for a in (root_m, mid_m, end_m))
    return np.linalg.norm(mid - root, axis=-1), np.linalg.norm(end - mid, axis=-1)
