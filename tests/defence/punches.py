"""A hand-checkable punch for the defence tests: minimum-jerk from guard to a target.

The hand moves along a straight line from ``start`` to ``end`` over ``T = 1.875 D / v``
(D the distance, v the peak speed: minimum jerk peaks at 1.875 times the mean speed),
sampled at 120 Hz with the onset (speed over 0.2 m/s) returned beside the samples.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

RATE_HZ = 120.0
ONSET_M_S = 0.2


def min_jerk(u: NDArray[np.float64]) -> NDArray[np.float64]:
    u = np.clip(u, 0.0, 1.0)
    return 10 * u**3 - 15 * u**4 + 6 * u**5


def punch(
    start_m: NDArray[np.float64],
    end_m: NDArray[np.float64],
    peak_m_s: float,
    begin_s: float = 0.5,
    hold_s: float = 0.3,
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Times ``(k,)``, positions ``(k, 3)`` and the onset time (s) of one punch."""
    d = float(np.linalg.norm(end_m - start_m))
    dur = 1.875 * d / peak_m_s
    t = np.arange(0.0, begin_s + dur + hold_s, 1.0 / RATE_HZ)
    s = min_jerk((t - begin_s) / dur)
    pos = start_m + s[:, None] * (end_m - start_m)
    speed = np.linalg.norm(np.gradient(pos, t, axis=0), axis=1)
    onset = float(t[np.argmax(speed > ONSET_M_S)])
    return t, pos, onset
