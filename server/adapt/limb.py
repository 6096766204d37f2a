"""Limbs as a line and a swivel angle (paper figure 8), and the elbow/knee they imply.

A limb i runs from its root P (shoulder, hip) to its end D (wrist, ankle); ``l_i``
is D - P over the limb's length. The middle joint (elbow, knee) lies on the circle
where the spheres about P and D meet; ``alpha_i`` says where on that circle: the
angle about the limb axis from a reference direction (the limb frame's ``a_i``
projected off the axis) to the half-plane holding the middle joint.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sparring.server.adapt import vec

Array = NDArray[np.float64]

#: A limb is never stretched past this fraction of its length (no hyperextension,
#: and the knee/elbow keeps a defined plane).
MAX_STRETCH = 0.9999


def reference(axis: Array, ref_world: Array) -> tuple[Array, Array]:
    """Unit reference ``r`` (``ref_world`` made orthogonal to ``axis``) and ``axis x r``."""
    r = vec.unit(ref_world - vec.dot(ref_world, axis)[..., None] * axis)
    return r, vec.cross(axis, r)


def swivel_angle(root: Array, mid: Array, end: Array, ref_world: Array) -> Array:
    """``(...)`` alpha of the middle joint about the root->end axis, radians."""
    axis = vec.unit(end - root)
    r, s = reference(axis, ref_world)
    m = mid - root
    return np.arctan2(vec.dot(m, s), vec.dot(m, r))


def swivel_dir(axis: Array, alpha: Array, ref_world: Array) -> Array:
    """Unit direction, orthogonal to ``axis``, of the half-plane at angle ``alpha``."""
    r, s = reference(axis, ref_world)
    return np.cos(alpha)[..., None] * r + np.sin(alpha)[..., None] * s


def reach(root: Array, target: Array, a_m: Array, b_m: Array) -> tuple[Array, NDArray[np.bool_]]:
    """The end point nearest ``target`` that the limb can reach, and whether it is exact.

    Clamped to ``[|a - b|, MAX_STRETCH (a + b)]`` from the root along the same line.
    """
    v = target - root
    d = vec.norm(v)
    lo = np.abs(a_m - b_m) * 1.0001 + 1e-9
    hi = MAX_STRETCH * (a_m + b_m)
    dc = np.minimum(np.maximum(d, lo), hi)  # np.clip costs several times more here
    end = root + v * (dc / np.maximum(d, 1e-12))[..., None]
    return end, d <= hi


def middle(root: Array, end: Array, swivel: Array, a_m: Array, b_m: Array) -> Array:
    """Elbow/knee at the meeting of the spheres (root, a) and (end, b), on the half-plane
    through the axis towards ``swivel`` (unit, orthogonal to the axis). ``end`` must be
    reachable (see ``reach``)."""
    v = end - root
    d = vec.norm(v)
    axis = v / np.maximum(d, 1e-12)[..., None]
    x = (a_m * a_m - b_m * b_m + d * d) / (2.0 * np.maximum(d, 1e-12))
    h = np.sqrt(np.maximum(a_m * a_m - x * x, 0.0))
    return root + axis * x[..., None] + swivel * h[..., None]


def carry_swivel(swivel: Array, old_axis: Array, new_axis: Array) -> Array:
    """The swivel direction moved with the limb axis by the shortest arc (keeps alpha
    relative to the limb's own motion, free of the reference's singular axis)."""
    moved = vec.apply(vec.mat_between(vec.unit(old_axis), new_axis), swivel)
    n = vec.unit(new_axis)
    return vec.unit(moved - vec.dot(moved, n)[..., None] * n)
