"""Smooth, eased interpolation of keyed channels (cubic Hermite, monotone tangents).

Why these tangents: Fritsch-Carlson (PCHIP) slopes never overshoot, so a key that is
a local extreme of a channel (the full extension of a strike, the top of a chamber)
stays exactly the extreme, and a held value (two equal keys) stays flat. The first
and last keys get zero slope, so every clip eases in and out of rest: the curve is
C1 (positions and speeds continuous), and the value at each key time is the key.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def tangents(t_s: ArrayLike, values: ArrayLike) -> Array:
    """Slopes ``(K, ...)`` per second at the keys ``(K,)`` of ``values`` ``(K, ...)``.

    Zero at both ends and where the channel turns (a key above or below both
    neighbours); elsewhere the weighted harmonic mean of the neighbouring secants.
    """
    t = np.asarray(t_s, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    m = np.zeros_like(v)
    if len(t) < 3:
        return m
    h = np.diff(t).reshape(-1, *([1] * (v.ndim - 1)))
    sec = np.diff(v, axis=0) / h
    h0, h1, s0, s1 = h[:-1], h[1:], sec[:-1], sec[1:]
    w0, w1 = 2.0 * h1 + h0, h1 + 2.0 * h0
    same = s0 * s1 > 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        mean = (w0 + w1) / (w0 / s0 + w1 / s1)
    m[1:-1] = np.where(same, mean, 0.0)
    return m


def sample(t_s: ArrayLike, values: ArrayLike, at_s: ArrayLike) -> Array:
    """Values ``(N, ...)`` at times ``at_s`` ``(N,)`` of keys ``(K, ...)`` at ``t_s`` ``(K,)``.

    Key times must increase strictly; times outside the keys hold the end values.
    """
    t = np.asarray(t_s, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    x = np.asarray(at_s, dtype=np.float64)
    if t.ndim != 1 or len(t) != len(v) or len(t) == 0:
        raise ValueError(f"{len(t)} key times for {len(v)} key values")
    if np.any(np.diff(t) <= 0.0):
        raise ValueError("key times must increase strictly")
    if len(t) == 1:
        return np.broadcast_to(v[0], (len(x), *v.shape[1:])).copy()
    m = tangents(t, v)
    x = np.clip(x, t[0], t[-1])
    i = np.clip(np.searchsorted(t, x, side="right") - 1, 0, len(t) - 2)
    h = t[i + 1] - t[i]
    s = ((x - t[i]) / h).reshape(-1, *([1] * (v.ndim - 1)))
    hb = h.reshape(s.shape)
    s2, s3 = s * s, s * s * s
    return (
        (2 * s3 - 3 * s2 + 1) * v[i]
        + (s3 - 2 * s2 + s) * hb * m[i]
        + (-2 * s3 + 3 * s2) * v[i + 1]
        + (s3 - s2) * hb * m[i + 1]
    )


def smoothstep(x: ArrayLike) -> Array:
    """``3x^2 - 2x^3`` on ``x`` clipped to [0, 1]: a C1 ramp with flat ends."""
    c = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    return c * c * (3.0 - 2.0 * c)
