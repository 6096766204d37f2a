"""Quaternion <-> rotation matrix conversions for the input edge (pure numpy, vectorised).

Quaternions are (x, y, z, w) as everywhere in Sparring. Matrices act on column vectors
(v_world = R @ v_body). Both functions work over any leading axes.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def quat_to_matrix(quat: npt.ArrayLike) -> FloatArray:
    """(..., 4) quaternions x, y, z, w (normalised here) -> (..., 3, 3) rotation matrices."""
    q = np.asarray(quat, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    rows = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def matrix_to_quat(matrix: npt.ArrayLike) -> FloatArray:
    """(..., 3, 3) rotation matrices -> (..., 4) unit quaternions x, y, z, w with w >= 0.

    Picks, per matrix, the numerically best of the four classic formulas (largest of the
    trace and the diagonal), so near-180-degree rotations stay accurate. The sign is made
    canonical (w >= 0) so equal rotations give equal quaternions.
    """
    R = np.asarray(matrix, dtype=np.float64)
    trace = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    candidates = np.stack(
        [_from_diagonal(R, i, trace) for i in range(3)] + [_from_trace(R, trace)], axis=-2
    )
    decision = np.stack([R[..., 0, 0], R[..., 1, 1], R[..., 2, 2], trace], axis=-1)
    best = np.argmax(decision, axis=-1)[..., None, None]
    q = np.take_along_axis(candidates, best, axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., 3:4] < 0, -q, q)


def _from_diagonal(R: FloatArray, i: int, trace: FloatArray) -> FloatArray:
    """Unnormalised quaternion from the formula that divides by the i-th diagonal term."""
    j, k = (i + 1) % 3, (i + 2) % 3
    q = np.empty((*R.shape[:-2], 4))
    q[..., i] = 1 - trace + 2 * R[..., i, i]
    q[..., j] = R[..., j, i] + R[..., i, j]
    q[..., k] = R[..., k, i] + R[..., i, k]
    q[..., 3] = R[..., k, j] - R[..., j, k]
    return q


def _from_trace(R: FloatArray, trace: FloatArray) -> FloatArray:
    """Unnormalised quaternion from the formula that divides by 1 + trace."""
    return np.stack(
        [
            R[..., 2, 1] - R[..., 1, 2],
            R[..., 0, 2] - R[..., 2, 0],
            R[..., 1, 0] - R[..., 0, 1],
            1 + trace,
        ],
        axis=-1,
    )


def is_rotation(matrix: npt.ArrayLike, tol: float = 1e-3) -> npt.NDArray[np.bool_]:
    """(..., 3, 3) -> (...,) True where the matrix is orthonormal with determinant +1 (within tol).

    tol allows for trackers that print matrix entries with about six decimals.
    """
    R = np.asarray(matrix, dtype=np.float64)
    gram = np.einsum("...ji,...jk->...ik", R, R)
    ortho = np.all(np.abs(gram - np.eye(3)) <= tol, axis=(-2, -1))
    return ortho & (np.abs(np.linalg.det(R) - 1.0) <= tol)
