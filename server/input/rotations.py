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


def _linear_forms() -> FloatArray:
    """(20, 10) weights: rows 0-15 give the four candidate formulas (4 components each), rows
    16-19 the decision terms (m00, m11, m22, trace), from features [1, m00, m01, ..., m22]."""
    names = ["1", "00", "01", "02", "10", "11", "12", "20", "21", "22"]
    forms = [
        ["1 +00 -11 -22", "+01 +10", "+02 +20", "+21 -12"],
        ["+01 +10", "1 -00 +11 -22", "+12 +21", "+02 -20"],
        ["+02 +20", "+12 +21", "1 -00 -11 +22", "+10 -01"],
        ["+21 -12", "+02 -20", "+10 -01", "1 +00 +11 +22"],
    ]
    rows = [term for formula in forms for term in formula] + ["+00", "+11", "+22", "+00 +11 +22"]
    weights = np.zeros((len(rows), len(names)))
    for r, row in enumerate(rows):
        for term in row.split():
            sign = -1.0 if term[0] == "-" else 1.0
            weights[r, names.index(term.lstrip("+-"))] += sign
    return weights


_FORMS = _linear_forms()


def matrix_to_quat(matrix: npt.ArrayLike) -> FloatArray:
    """(..., 3, 3) rotation matrices -> (..., 4) unit quaternions x, y, z, w with w >= 0.

    Picks, per matrix, the numerically best of the four classic formulas (the one dividing
    by the largest of the trace and the diagonal terms), so near-180-degree rotations stay
    accurate. Every formula is linear in the matrix entries, so one matrix product gives all
    of them (numpy's per-call overhead dominates for the few bodies of a frame). The sign is
    made canonical (w >= 0) so equal rotations give equal quaternions.
    """
    R = np.asarray(matrix, dtype=np.float64)
    lead = R.shape[:-2]
    flat = R.reshape(-1, 9)
    features = np.concatenate([np.ones((flat.shape[0], 1)), flat], axis=1)
    forms = features @ _FORMS.T  # (n, 20)
    best = np.argmax(forms[:, 16:], axis=1)
    q = forms[:, :16].reshape(-1, 4, 4)[np.arange(flat.shape[0]), best]
    q *= np.where(q[:, 3:4] < 0, -1.0, 1.0) / np.sqrt(np.sum(q * q, axis=-1, keepdims=True))
    return q.reshape((*lead, 4))


def is_rotation(matrix: npt.ArrayLike, tol: float = 1e-3) -> npt.NDArray[np.bool_]:
    """(..., 3, 3) -> (...,) True where the matrix is orthonormal with determinant +1 (within tol).

    tol allows for trackers that print matrix entries with about six decimals.
    """
    R = np.asarray(matrix, dtype=np.float64)
    gram = np.einsum("...ji,...jk->...ik", R, R)
    ortho = np.all(np.abs(gram - np.eye(3)) <= tol, axis=(-2, -1))
    return ortho & (np.abs(np.linalg.det(R) - 1.0) <= tol)
