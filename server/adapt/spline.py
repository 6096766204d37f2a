"""The spine as a curve: Catmull-Rom through its joints, resampled at any lengths.

The control points sit at normalised arc parameters ``u`` (cumulative bone length
over total length, 0 at the Hips, 1 at the Neck). Sampling at another character's
parameters ``v`` is linear in the points, so it is one ``(K, K)`` weight matrix per
(source, character) pair, applied to every frame with one matmul. The curve passes
through its control points, so sampling at ``u`` itself gives them back exactly.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def _ghosts(k: int) -> Array:
    """``(K + 2, K)``: the points with reflected end ghosts P[-1], P[K]."""
    e = np.zeros((k + 2, k))
    e[1:-1] = np.eye(k)
    e[0, 0], e[0, 1] = 2.0, -1.0
    e[-1, -1], e[-1, -2] = 2.0, -1.0
    return e


def _basis(t: Array) -> Array:
    """``(..., 4)`` uniform Catmull-Rom weights of P[i-1], P[i], P[i+1], P[i+2]."""
    t2, t3 = t * t, t * t * t
    return 0.5 * np.stack(
        (-t3 + 2 * t2 - t, 3 * t3 - 5 * t2 + 2, -3 * t3 + 4 * t2 + t, t3 - t2), axis=-1
    )


def weights(u: Array, v: Array) -> Array:
    """``(..., M, K)`` weights sampling the curve with knots ``u`` (``(..., K)``,
    increasing from 0 to 1) at parameters ``v`` (``(..., M)`` in [0, 1])."""
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    k = u.shape[-1]
    shape = np.broadcast_shapes(u.shape[:-1], v.shape[:-1])
    u = np.broadcast_to(u, (*shape, k))
    v = np.broadcast_to(v, (*shape, v.shape[-1]))
    seg = np.sum(v[..., :, None] >= u[..., None, 1:-1], axis=-1)  # (..., M) in [0, K-2]
    lo = np.take_along_axis(u, seg, axis=-1)
    hi = np.take_along_axis(u, seg + 1, axis=-1)
    t = np.clip((v - lo) / np.maximum(hi - lo, 1e-12), 0.0, 1.0)
    w_ext = np.zeros((*shape, v.shape[-1], k + 2))
    cols = seg[..., None] + np.arange(4)
    np.put_along_axis(w_ext, cols, _basis(t), axis=-1)
    return w_ext @ _ghosts(k)


def knots(lengths_m: Array) -> Array:
    """``(..., K + 1)`` normalised arc parameters of a chain of ``K`` bones."""
    c = np.cumsum(lengths_m, axis=-1)
    return np.concatenate((np.zeros((*c.shape[:-1], 1)), c / c[..., -1:]), axis=-1)


def resampling(u: Array, lengths_m: Array) -> Array:
    """``weights(u, knots(lengths_m))``, remembered for the last few (clip, bodies)
    pairs: the tick decodes the same clips onto the same characters frame after
    frame, and building the weights costs more than applying them. Read-only."""
    u = np.ascontiguousarray(u, dtype=np.float64)
    lengths = np.ascontiguousarray(lengths_m, dtype=np.float64)
    return _resampling(u.tobytes(), u.shape, lengths.tobytes(), lengths.shape)


@lru_cache(maxsize=64)
def _resampling(
    u: bytes, u_shape: tuple[int, ...], lengths: bytes, l_shape: tuple[int, ...]
) -> Array:
    w = weights(np.frombuffer(u).reshape(u_shape), knots(np.frombuffer(lengths).reshape(l_shape)))
    w.flags.writeable = False
    return w
