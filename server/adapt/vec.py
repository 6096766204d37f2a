"""Small vector and rotation kernels for the adaptation hot paths.

``server.motion.quat`` is the general library; these are the few operations the
tick repeats on tiny arrays, written without its checks and fallbacks (each numpy
call costs about a microsecond there, so fewer calls is what makes it fast).
Vectors are ``(..., 3)``, quaternions ``(..., 4)`` in (x, y, z, w) order.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
_TINY = 1e-12


_I1 = np.array([1, 2, 0])
_I2 = np.array([2, 0, 1])


def cross(a: Array, b: Array) -> Array:
    """Cross product (``np.cross`` spends ~3x longer on axis bookkeeping at these sizes)."""
    return a[..., _I1] * b[..., _I2] - a[..., _I2] * b[..., _I1]


def norm(v: Array) -> Array:
    """``(...)`` Euclidean lengths of ``(..., 3)`` vectors."""
    return np.sqrt(np.einsum("...i,...i->...", v, v))


def unit(v: Array) -> Array:
    """``v`` scaled to unit length (zero vectors stay zero)."""
    return v / np.maximum(norm(v), _TINY)[..., None]


def dot(a: Array, b: Array) -> Array:
    return np.einsum("...i,...i->...", a, b)


def rotate(q: Array, v: Array) -> Array:
    """Rotate vectors ``v`` by unit quaternions ``q`` (broadcasting)."""
    u = q[..., :3]
    t = 2.0 * cross(u, v)
    return v + q[..., 3:4] * t + cross(u, t)


def unrotate(q: Array, v: Array) -> Array:
    """Rotate ``v`` by the inverse of ``q``."""
    u = -q[..., :3]
    t = 2.0 * cross(u, v)
    return v + q[..., 3:4] * t + cross(u, t)


def qmul(a: Array, b: Array) -> Array:
    """Hamilton product ``a * b`` ("b, then a")."""
    av, aw = a[..., :3], a[..., 3:4]
    bv, bw = b[..., :3], b[..., 3:4]
    xyz = aw * bv + bw * av + cross(av, bv)
    w = aw * bw - np.sum(av * bv, axis=-1, keepdims=True)
    return np.concatenate((xyz, w), axis=-1)


def between(u: Array, v: Array) -> Array:
    """Shortest-arc rotation taking direction ``u`` to ``v`` (not for opposite vectors).

    The callers only correct bones by small swings, so the half-turn case of
    ``quat.between`` is not needed here.
    """
    w = norm(u) * norm(v) + dot(u, v)
    q = np.concatenate((cross(u, v), w[..., None]), axis=-1)
    return q / np.maximum(np.sqrt(np.einsum("...i,...i->...", q, q)), _TINY)[..., None]


def clamp_angle(q: Array, max_rad: Array | float) -> Array:
    """``q`` with its rotation angle clamped to ``max_rad`` about the same axis."""
    q = np.where(q[..., 3:4] < 0.0, -q, q)
    s = norm(q[..., :3])
    half = np.arctan2(s, q[..., 3])
    lim = np.minimum(half, 0.5 * np.asarray(max_rad))
    axis = q[..., :3] / np.maximum(s, _TINY)[..., None]
    return np.concatenate((axis * np.sin(lim)[..., None], np.cos(lim)[..., None]), axis=-1)


def angle_of(q: Array) -> Array:
    """Rotation angle in [0, pi] of unit quaternions."""
    return 2.0 * np.arctan2(norm(q[..., :3]), np.abs(q[..., 3]))


def smoothstep5(s: Array) -> Array:
    """Minimum-jerk ramp 0 -> 1 on [0, 1] (zero speed and acceleration at both ends)."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))
