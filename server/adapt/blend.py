"""Joining a strike to the current motion (paper 3.4): contact synchronisation, then
inertialisation or a crossfade with continuously changing weights.

Synchronisation: a kick starts only from a planted support foot, in the current
motion and in the strike clip alike, so the blend never swaps or drags a foot;
``sync`` says how many frames to wait and which strike frame to start from.
Inertialisation (the offset between the two motions at the switch, faded to zero
over a fixed time) needs only the last two frames of the current
motion, so it suits the tick; the crossfade is the paper's weighted blend of two
motions running side by side. Both work on local rotations ``(..., J, 4)`` and the
root position, vectorised over frames and joints.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sparring.server.adapt import vec
from sparring.server.motion import quat

Array = NDArray[np.float64]
BLEND_S = 0.2
MIN_HOLD_FRAMES = 3


def sync(
    current_planted: NDArray[np.bool_],
    now: int,
    strike_planted: NDArray[np.bool_],
    support: int,
    earliest_start: int = 0,
    min_hold: int = MIN_HOLD_FRAMES,
) -> tuple[int, int]:
    """(frames to wait from ``now`` in the current motion, strike frame to start at).

    Waits until the current motion's ``support`` foot (0 left, 1 right) is planted for
    ``min_hold`` frames in a row; starts the strike at its first frame at or after
    ``earliest_start`` with that foot planted. ``(-1, -1)`` if either never happens.
    """

    def first_hold(planted: NDArray[np.bool_], start: int) -> int:
        run = np.convolve(planted[start:, support].astype(int), np.ones(min_hold, int), "valid")
        hits = np.flatnonzero(run == min_hold)
        return int(hits[0]) if hits.size else -1

    wait = first_hold(current_planted, now)
    begin = first_hold(strike_planted, earliest_start)
    if wait < 0 or begin < 0:
        return -1, -1
    return wait, earliest_start + begin


def _log(q: Array) -> Array:
    """Rotation vectors (axis * angle) of quaternions, short way round."""
    q = np.where(q[..., 3:4] < 0.0, -q, q)
    s = vec.norm(q[..., :3])
    ang = 2.0 * np.arctan2(s, q[..., 3])
    return q[..., :3] * np.where(s > 1e-12, ang / np.maximum(s, 1e-12), 2.0)[..., None]


def _exp(r: Array) -> Array:
    ang = vec.norm(r)
    return quat.from_axis_angle(vec.unit(r), ang)


def decay(x0: Array, v0: Array, t_s: Array, duration_s: float) -> Array:
    """Offset ``x0`` with speed ``v0`` fading to exactly zero at ``duration_s``:
    ``(x0 + v0 t)(1 - s(t / T))`` with ``s`` minimum-jerk, so it leaves no residue by
    the contact frame. Returns ``(T, ...)``."""
    t = t_s.reshape(-1, *([1] * x0.ndim))
    return (x0 + v0 * t) * (1.0 - vec.smoothstep5(t / max(duration_s, 1e-9)))


def inertialize(
    prev_lrot: Array,
    prev_root_m: Array,
    lrot: Array,
    root_m: Array,
    dt_s: float,
    blend_s: float = BLEND_S,
) -> tuple[Array, Array]:
    """The new motion (``lrot`` ``(F, J, 4)``, ``root_m`` ``(F, 3)``) starting from where
    the old one left off (its last two frames ``prev_lrot`` ``(2, J, 4)``,
    ``prev_root_m`` ``(2, 3)``), the difference gone after ``blend_s``."""
    t = np.arange(lrot.shape[0], dtype=np.float64) * dt_s
    half = blend_s
    off = _log(quat.mul(prev_lrot[1], quat.inv(lrot[0])))
    v_old = _log(quat.mul(prev_lrot[1], quat.inv(prev_lrot[0]))) / dt_s
    v_new = _log(quat.mul(lrot[1], quat.inv(lrot[0]))) / dt_s
    rot_off = decay(off, v_old - v_new, t, half)
    pos_off = decay(
        prev_root_m[1] - root_m[0],
        (prev_root_m[1] - prev_root_m[0] - root_m[1] + root_m[0]) / dt_s,
        t,
        half,
    )
    return quat.mul(_exp(rot_off), lrot), root_m + pos_off


def crossfade(
    a_lrot: Array, a_root_m: Array, b_lrot: Array, b_root_m: Array, weight: Array
) -> tuple[Array, Array]:
    """Per-frame blend from motion a to b with weights ``(F,)`` in [0, 1] (slerp per joint)."""
    w = np.asarray(weight, dtype=np.float64)
    lrot = quat.slerp(a_lrot, b_lrot, np.broadcast_to(w[:, None], a_lrot.shape[:-1]))
    return lrot, (1.0 - w[:, None]) * a_root_m + w[:, None] * b_root_m


def ramp(n_frames: int, blend_frames: int) -> Array:
    """``(F,)`` minimum-jerk weights from 0 to 1 over the first ``blend_frames``."""
    return vec.smoothstep5(np.arange(n_frames) / max(blend_frames, 1))
