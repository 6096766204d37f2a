"""Kovar's alignment distance between weighted point clouds (paper 3.2.2, eq. 3-5).

Two postures are compared after the best rotation about the vertical axis and the
best floor translation: ``min over theta, x0, z0 of sum_i w_i |p_i - T(P'_i)|^2`` with
``T(P') = R_y(theta) P' + (x0, 0, z0)`` and ``R_y`` the right-handed turn about +Y
(``x -> x cos + z sin``, ``z -> -x sin + z cos``, as ``quat.yaw_rotation``).

The closed form, derived here because the paper's eq. 4-5 are misprinted (they swap
``cos`` and ``sin`` on the ``z'`` terms) and its eq. 3 has the wrong sign in the
denominator: with ``W = sum w``, weighted sums ``X = sum w x`` (and ``Z, X', Z'``),

    theta = atan2( sum w (x z' - x' z) - (X Z' - X' Z) / W ,
                   sum w (x x' + z z') - (X X' + Z Z') / W )
    x0 = (X - X' cos(theta) - Z' sin(theta)) / W
    z0 = (Z + X' sin(theta) - Z' cos(theta)) / W

``atan2`` rather than ``arctan``: the quotient alone cannot tell the minimum from the
maximum half a turn away. The translation matches the weighted centroids; the angle
maximises ``sum w u . R u'`` over the centred horizontal coordinates ``u``, whose
maximum is ``sqrt(A^2 + B^2)`` (A, B the two atan2 arguments), so the minimum cost is
``sum w (|u|^2 + |u'|^2 + (y - y')^2) - 2 sqrt(A^2 + B^2)`` with no trigonometry.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
ArrayLikeF = float | NDArray[np.floating]


@dataclass(frozen=True)
class Alignment:
    """Best yaw and floor translation taking clouds ``P'`` onto clouds ``p``.

    Attributes:
        yaw_rad: ``(...)`` rotation about +Y.
        x0, z0: ``(...)`` floor translation, in the clouds' length unit.
        cost: ``(...)`` the minimised weighted sum of squared distances (>= 0).
    """

    yaw_rad: Array
    x0: Array
    z0: Array
    cost: Array


def _weights(weights: NDArray[np.floating] | None, n: int) -> Array:
    w: Array = np.ones(n) if weights is None else np.asarray(weights, dtype=np.float64)
    if w.shape != (n,) or np.any(w < 0) or not w.sum() > 0:
        raise ValueError(f"weights must be ({n},), non-negative, not all zero")
    return w


def align(
    p: NDArray[np.floating], p2: NDArray[np.floating], w: NDArray[np.floating] | None = None
) -> Alignment:
    """Closed-form alignment of clouds ``p2`` onto ``p`` (``(..., N, 3)`` each, broadcasting)."""
    p = np.asarray(p, dtype=np.float64)
    p2 = np.asarray(p2, dtype=np.float64)
    w = _weights(w, p.shape[-2])
    W = w.sum()
    X, Z = p[..., 0] @ w, p[..., 2] @ w
    X2, Z2 = p2[..., 0] @ w, p2[..., 2] @ w
    x, z, x2, z2 = p[..., 0], p[..., 2], p2[..., 0], p2[..., 2]
    A = (x * x2 + z * z2) @ w - (X * X2 + Z * Z2) / W
    B = (x * z2 - x2 * z) @ w - (X * Z2 - X2 * Z) / W
    theta = np.arctan2(B, A)
    c, s = np.cos(theta), np.sin(theta)
    x0 = (X - X2 * c - Z2 * s) / W
    z0 = (Z + X2 * s - Z2 * c) / W
    spread = (x**2 + z**2 + x2**2 + z2**2) @ w - (X**2 + Z**2 + X2**2 + Z2**2) / W
    dy = ((p[..., 1] - p2[..., 1]) ** 2) @ w
    cost = np.maximum(spread + dy - 2.0 * np.hypot(A, B), 0.0)
    return Alignment(theta, x0, z0, cost)


def transform(
    points: NDArray[np.floating], yaw_rad: ArrayLikeF, x0: ArrayLikeF, z0: ArrayLikeF
) -> Array:
    """``R_y(yaw) points + (x0, 0, z0)`` for ``(..., 3)`` points (parameters broadcast)."""
    pts = np.asarray(points, dtype=np.float64)
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    out = np.empty(np.broadcast_shapes(pts.shape, (*np.shape(c), 3)))
    out[..., 0] = pts[..., 0] * c + pts[..., 2] * s + x0
    out[..., 1] = pts[..., 1]
    out[..., 2] = -pts[..., 0] * s + pts[..., 2] * c + z0
    return out


def inverse_transform(
    points: NDArray[np.floating], yaw_rad: ArrayLikeF, x0: ArrayLikeF, z0: ArrayLikeF
) -> Array:
    """The inverse of ``transform`` with the same parameters."""
    pts = np.asarray(points, dtype=np.float64)
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    dx, dz = pts[..., 0] - x0, pts[..., 2] - z0
    out = np.empty(np.broadcast_shapes(pts.shape, (*np.shape(c), 3)))
    out[..., 0] = dx * c - dz * s
    out[..., 1] = pts[..., 1]
    out[..., 2] = dx * s + dz * c
    return out
