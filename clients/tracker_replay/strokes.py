"""The path of one punching hand: a line or a horizontal arc, run on a minimum-jerk profile.

Pure geometry and timing (arrays in, arrays out; world metres, seconds). A stroke is a
polyline from the guard to its end, parametrised by arc length ``sigma`` in ``[0, L]``.
The hand runs along it as ``sigma(t) = L * s(tau)``, ``tau = (t - start) / T``, with ``s``
the minimum-jerk ramp ``10 tau^3 - 15 tau^4 + 6 tau^5``: its speed ``L * s'(tau) / T`` is 0
at both ends and peaks at ``tau = 0.5`` at ``1.875 L / T``, so ``T = 1.875 L / v`` gives a
peak speed of exactly ``v`` (on a polyline parametrised by its own length the speed along
it is the speed in space).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sparring.server.adapt.vec import smoothstep5

Array = NDArray[np.float64]

PEAK_RATE = 1.875  # max of s'(tau) = 30 tau^2 (1 - tau)^2, at tau = 0.5
PATH_POINTS = 257  # vertices of a stroke's polyline: 2-3 mm apart on a 0.6 m stroke
_TAU = np.linspace(0.0, 1.0, 4097)
_S = smoothstep5(_TAU)


def rate(tau: ArrayLike) -> Array:
    """``s'(tau)`` of the minimum-jerk ramp (0 outside ``[0, 1]``)."""
    u = np.clip(np.asarray(tau, dtype=np.float64), 0.0, 1.0)
    return 30.0 * u * u * (1.0 - u) ** 2


def tau_of_progress(s: ArrayLike) -> Array:
    """The ``tau`` at which the ramp has covered the fraction ``s`` (inverse of ``s(tau)``)."""
    return np.asarray(np.interp(np.asarray(s, dtype=np.float64), _S, _TAU), dtype=np.float64)


def tau_at_speed(speed_m_s: float, length_m: float, duration_s: float) -> float:
    """The first ``tau`` at which a stroke of ``length_m`` over ``duration_s`` moves at
    ``speed_m_s`` (must not exceed its peak): ``tau (1 - tau) = sqrt(c / 30)`` solved on
    the rising half, with ``c = speed * T / L``."""
    x = np.sqrt(speed_m_s * duration_s / length_m / 30.0)
    return float(0.5 - 0.5 * np.sqrt(max(1.0 - 4.0 * x, 0.0)))


def reach_end(start_m: Array, target_m: Array, shoulder_m: Array, reach_m: float) -> Array:
    """``(3,)`` where a straight stroke from ``start_m`` towards ``target_m`` ends: the target
    if it lies within ``reach_m`` of ``shoulder_m``, else the point of the line at that reach
    (``start_m`` must be inside the reach)."""
    d, w = target_m - start_m, start_m - shoulder_m
    if np.linalg.norm(target_m - shoulder_m) <= reach_m:
        return np.array(target_m, dtype=np.float64)
    a, b, c = d @ d, d @ w, w @ w - reach_m**2
    return start_m + d * (-b + np.sqrt(b * b - a * c)) / a


def arc_points(start_m: Array, end_m: Array, side: Array, bulge_m: float) -> Array:
    """``(PATH_POINTS, 3)`` from ``start_m`` to ``end_m``, bowed ``bulge_m * sin(pi u)``
    along the unit ``side`` at chord fraction ``u`` (0: a straight line)."""
    u = np.linspace(0.0, 1.0, PATH_POINTS)[:, None]
    return start_m + u * (end_m - start_m) + bulge_m * np.sin(np.pi * u) * side


def within_reach(points_m: Array, shoulder_m: Array, reach_m: float) -> Array:
    """``points_m`` ``(N, 3)`` pulled radially onto the reach sphere where beyond it (an
    arc's bow may bulge past the reach its chord was clipped to)."""
    rel = points_m - shoulder_m
    r = np.linalg.norm(rel, axis=1, keepdims=True)
    return shoulder_m + rel * np.minimum(1.0, reach_m / np.maximum(r, 1e-12))


def hook_side(chord_m: Array, outward: Array) -> Array:
    """``(3,)`` horizontal unit vector across ``chord_m``, on the side of ``outward``
    (the punching hand's own side), for a hook's bow."""
    flat = np.array([chord_m[0], 0.0, chord_m[2]])
    flat /= max(float(np.linalg.norm(flat)), 1e-12)
    side = outward - (outward @ flat) * flat
    side[1] = 0.0
    n = float(np.linalg.norm(side))
    return side / n if n > 1e-9 else np.array(outward, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class Stroke:
    """A hand's way out: ``points_m`` ``(N, 3)`` polyline, run in ``duration_s`` from
    ``start_s`` so that its peak speed is ``speed_m_s``."""

    points_m: Array
    start_s: float
    speed_m_s: float
    sigma_m: Array = field(init=False, repr=False)  # (N,) arc length at each vertex, m

    def __post_init__(self) -> None:
        steps = np.linalg.norm(np.diff(self.points_m, axis=0), axis=1)
        object.__setattr__(self, "sigma_m", np.concatenate(([0.0], np.cumsum(steps))))

    @property
    def length_m(self) -> float:
        return float(self.sigma_m[-1])

    @property
    def duration_s(self) -> float:
        return PEAK_RATE * self.length_m / self.speed_m_s

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def progress(self, t_s: ArrayLike) -> Array:
        """``s(tau)`` in ``[0, 1]`` at times ``t_s`` (``(...)``): 0 before, 1 after."""
        return smoothstep5((np.asarray(t_s, dtype=np.float64) - self.start_s) / self.duration_s)

    def at(self, t_s: ArrayLike) -> Array:
        """``(..., 3)`` hand position at times ``t_s`` (``(...)``), metres."""
        sigma = self.progress(t_s) * self.length_m
        cum = self.sigma_m
        return np.stack([np.interp(sigma, cum, self.points_m[:, i]) for i in range(3)], axis=-1)

    def closest(self, target_m: Array) -> tuple[float, float]:
        """``(time_s, distance_m)``: when the stroke first comes closest to ``target_m`` (at a
        vertex; vertices are a few mm apart) and how close."""
        gaps = np.linalg.norm(self.points_m - target_m, axis=1)
        i = int(np.argmin(gaps))
        tau = float(tau_of_progress(self.sigma_m[i] / self.length_m))
        return self.start_s + tau * self.duration_s, float(gaps[i])

    def onset_s(self, speed_m_s: float) -> float:
        """The first time the hand's speed along the stroke reaches ``speed_m_s``."""
        tau = tau_at_speed(speed_m_s, self.length_m, self.duration_s)
        return self.start_s + tau * self.duration_s
