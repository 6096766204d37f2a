"""Small vector and rotation kernels for the adaptation hot paths.

``sparring.server.motion.quat`` is the general library; these are the few operations the
tick repeats on tiny arrays, written without its checks and fallbacks (each numpy
call costs about a microsecond there, so fewer calls is what makes it fast).
Vectors are ``(..., 3)``, quaternions ``(..., 4)`` in (x, y, z, w) order.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import quat

Array = NDArray[np.float64]
_TINY = 1e-12


cross = quat.cross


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


# Rotation matrices ``(..., 3, 3)``: the decode/solve hot path composes and applies
# rotations with one matmul/einsum call each, where a quaternion product or rotation
# costs a dozen numpy calls.

_EYE = np.eye(3)
#: Levi-Civita symbol: ``skew(w)_ij = -eps_ijk w_k``.
_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0
_NEG_EPS = -_EPS


def apply(m: Array, v: Array) -> Array:
    """``m @ v`` for matrices ``(..., 3, 3)`` and vectors ``(..., 3)`` (broadcasting)."""
    return np.einsum("...ij,...j->...i", m, v)


def apply_t(m: Array, v: Array) -> Array:
    """``m.T @ v``: the inverse rotation."""
    return np.einsum("...ji,...j->...i", m, v)


def mat_of_quat(q: Array) -> Array:
    """``(..., 3, 3)`` matrices of unit quaternions ``(..., 4)``."""
    x, y, z, w = (q[..., i] for i in range(4))
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz, xw, yw, zw = x * y, x * z, y * z, x * w, y * w, z * w
    m = np.stack(
        (
            1 - 2 * (yy + zz),
            2 * (xy - zw),
            2 * (xz + yw),
            2 * (xy + zw),
            1 - 2 * (xx + zz),
            2 * (yz - xw),
            2 * (xz - yw),
            2 * (yz + xw),
            1 - 2 * (xx + yy),
        ),
        axis=-1,
    )
    return m.reshape(*q.shape[:-1], 3, 3)


def quat_of_mat(m: Array) -> Array:
    """``(..., 4)`` unit quaternions (w >= 0 not guaranteed) of rotation matrices.

    Shepperd's method: of the four rows ``4 q_i q`` (i = x, y, z, w) computed from
    the matrix, the one with the largest ``q_i`` is normalised, so precision never
    suffers from a square root of a small number.
    """
    m00, m01, m02 = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    m10, m11, m12 = m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    m20, m21, m22 = m[..., 2, 0], m[..., 2, 1], m[..., 2, 2]
    a, b, c = m21 - m12, m02 - m20, m10 - m01
    d, e, f = m01 + m10, m02 + m20, m12 + m21
    rows = np.stack(
        (
            1 + m00 - m11 - m22,
            d,
            e,
            a,
            d,
            1 - m00 + m11 - m22,
            f,
            b,
            e,
            f,
            1 - m00 - m11 + m22,
            c,
            a,
            b,
            c,
            1 + m00 + m11 + m22,
        ),
        axis=-1,
    ).reshape(*m.shape[:-2], 4, 4)
    k = np.argmax(np.diagonal(rows, axis1=-2, axis2=-1), axis=-1)
    q = np.take_along_axis(rows, k[..., None, None], axis=-2)[..., 0, :]
    return q / np.sqrt(np.einsum("...i,...i->...", q, q))[..., None]


def skew(w: Array) -> Array:
    """``(..., 3, 3)`` cross-product matrices: ``skew(w) @ v = w x v``."""
    return np.einsum("ijk,...k->...ij", _NEG_EPS, w)


def mat_axis_angle(axis: Array, angle: Array) -> Array:
    """Rodrigues: rotation by ``angle`` (``(...)``) about unit ``axis`` (``(..., 3)``);
    a zero angle gives exactly the identity, whatever the axis."""
    c, s = np.cos(angle)[..., None, None], np.sin(angle)[..., None, None]
    outer = axis[..., :, None] * axis[..., None, :]
    return c * _EYE + s * skew(axis) + (1.0 - c) * outer


def mat_between(u: Array, v: Array) -> Array:
    """Shortest-arc rotation matrix taking unit direction ``u`` to the direction of
    ``v`` (any length; not for opposite directions, which the callers never meet:
    they correct bones by small swings)."""
    v = unit(v)
    w = cross(u, v)
    c = dot(u, v)[..., None, None]
    outer = w[..., :, None] * w[..., None, :]
    return c * _EYE + skew(w) + outer / np.maximum(1.0 + c, _TINY)
