"""Quaternion arithmetic on numpy arrays, vectorised over any leading axes.

Glossary
--------
- quaternion: ``(..., 4)`` array in the order **(x, y, z, w)**, as scipy's
  ``Rotation.as_quat()`` and VRPN; unit length unless said otherwise.
- ``lrot`` / ``grot``: a joint's rotation local to its parent / in the world frame.
- ``mul(a, b)``: the rotation "b, then a" (a applied to the result of b), so
  ``grot[child] = mul(grot[parent], lrot[child])``.
- ``apply(q, v)``: rotate the vector(s) ``v`` (``(..., 3)``) by ``q``.
- Euler orders follow BVH channel order, upper case = intrinsic (scipy's convention):
  ``"ZXY"`` means R = Rz @ Rx @ Ry.

scipy's ``Rotation`` does the conversions (Euler, matrices, rotation vectors); the
products below are written out because the hot paths (forward kinematics over all
frames, constraint solving for a hundred characters) call them on small arrays
thousands of times a tick, where ``Rotation``'s object construction costs more than
the arithmetic (measured here: ``mul`` is about 5x faster on (60, 22, 4) arrays).
``Rotation`` is imported by the conversions that use it: scipy.spatial takes 0.3-0.6 s
to import, which every ``sparring`` command would otherwise pay before it can even
reject a bad flag.
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def identity(shape: tuple[int, ...] = ()) -> Array:
    """Identity quaternions of shape ``shape + (4,)``."""
    q = np.zeros((*shape, 4))
    q[..., 3] = 1.0
    return q


def normalize(q: ArrayLike) -> Array:
    """Unit quaternions ``(..., 4)``; the sign is kept."""
    q = np.asarray(q, dtype=np.float64)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def mul(a: ArrayLike, b: ArrayLike) -> Array:
    """Hamilton product ``a * b`` of ``(..., 4)`` quaternions (broadcasting)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack(
        (
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ),
        axis=-1,
    )


def inv(q: ArrayLike) -> Array:
    """Inverse of unit quaternions (the conjugate)."""
    q = np.asarray(q, dtype=np.float64)
    return q * np.array([-1.0, -1.0, -1.0, 1.0])


_I1 = np.array([1, 2, 0])
_I2 = np.array([2, 0, 1])


def cross(a: ArrayLike, b: ArrayLike) -> Array:
    """Cross product of ``(..., 3)`` vectors (broadcasting).

    ``np.cross`` spends most of its time on axis bookkeeping (``moveaxis``) at the sizes
    the tick uses: this is 3-4x faster on one vector or one skeleton's joints.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    return a[..., _I1] * b[..., _I2] - a[..., _I2] * b[..., _I1]


def apply(q: ArrayLike, v: ArrayLike) -> Array:
    """Rotate vectors ``v`` ``(..., 3)`` by unit quaternions ``q`` ``(..., 4)``."""
    q = np.asarray(q, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    u = q[..., :3]
    t = 2.0 * cross(u, v)
    return v + q[..., 3:4] * t + cross(u, t)


def between(u: ArrayLike, v: ArrayLike) -> Array:
    """Shortest-arc rotations taking directions ``u`` to ``v`` (``(..., 3)``, any length).

    Opposite vectors get a half-turn about an axis perpendicular to ``u``.
    """
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    un = u / np.maximum(np.linalg.norm(u, axis=-1, keepdims=True), 1e-300)
    vn = v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-300)
    w = 1.0 + np.sum(un * vn, axis=-1, keepdims=True)
    axis = cross(un, vn)
    opposite = w[..., 0] < 1e-9
    if np.any(opposite):
        helper = np.where(np.abs(un[..., :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
        perp = cross(un, helper)
        perp /= np.linalg.norm(perp, axis=-1, keepdims=True)
        axis = np.where(opposite[..., None], perp, axis)
        w = np.where(opposite[..., None], 0.0, w)
    return normalize(np.concatenate((axis, w), axis=-1))


def from_axis_angle(axis: ArrayLike, angle_rad: ArrayLike) -> Array:
    """Rotations of ``angle_rad`` (``(...)``) about unit ``axis`` (``(..., 3)``)."""
    axis = np.asarray(axis, dtype=np.float64)
    half = 0.5 * np.asarray(angle_rad, dtype=np.float64)[..., None]
    return np.concatenate((axis * np.sin(half), np.cos(half)), axis=-1)


def from_euler(order: str, angles_rad: ArrayLike) -> Array:
    """Quaternions from intrinsic Euler angles ``(..., 3)`` in ``order`` (e.g. ``"ZXY"``)."""
    from scipy.spatial.transform import Rotation

    angles = np.asarray(angles_rad, dtype=np.float64)
    flat = Rotation.from_euler(order, angles.reshape(-1, 3)).as_quat()
    return flat.reshape(*angles.shape[:-1], 4)


def to_euler(order: str, q: ArrayLike) -> Array:
    """Intrinsic Euler angles ``(..., 3)`` in radians, in ``order``, from quaternions."""
    from scipy.spatial.transform import Rotation

    q = np.asarray(q, dtype=np.float64)
    with warnings.catch_warnings():
        # At gimbal lock scipy picks one of the equivalent angle sets: the rotation is exact.
        warnings.filterwarnings("ignore", message="Gimbal lock detected")
        flat = Rotation.from_quat(q.reshape(-1, 4)).as_euler(order)
    return flat.reshape(*q.shape[:-1], 3)


def from_matrix(m: ArrayLike) -> Array:
    """Quaternions from rotation matrices ``(..., 3, 3)``."""
    from scipy.spatial.transform import Rotation

    m = np.asarray(m, dtype=np.float64)
    return Rotation.from_matrix(m.reshape(-1, 3, 3)).as_quat().reshape(*m.shape[:-2], 4)


def yaw_rotation(yaw_rad: ArrayLike) -> Array:
    """Rotations about the world's vertical axis +Y (``(...)`` -> ``(..., 4)``)."""
    half = 0.5 * np.asarray(yaw_rad, dtype=np.float64)
    q = np.zeros((*half.shape, 4))  # written out: every fighter turns its clip every tick
    q[..., 1], q[..., 3] = np.sin(half), np.cos(half)
    return q


def slerp(a: ArrayLike, b: ArrayLike, t: ArrayLike) -> Array:
    """Spherical interpolation from ``a`` to ``b`` at ``t`` in [0, 1], along the short way."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)[..., None]
    dot = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(dot < 0.0, -b, b)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin = np.sin(theta)
    near = sin < 1e-6
    safe = np.where(near, 1.0, sin)
    wa = np.where(near, 1.0 - t, np.sin((1.0 - t) * theta) / safe)
    wb = np.where(near, t, np.sin(t * theta) / safe)
    return normalize(wa * a + wb * b)


def angle(q: ArrayLike) -> Array:
    """Rotation angle in radians, in [0, pi], of unit quaternions ``(..., 4)``."""
    q = np.asarray(q, dtype=np.float64)
    return 2.0 * np.arctan2(np.linalg.norm(q[..., :3], axis=-1), np.abs(q[..., 3]))
