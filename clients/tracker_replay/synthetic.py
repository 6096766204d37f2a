"""A synthetic tracked user: a head that walks about a 3 m x 3 m room.

A pure function of time (no clock, no randomness at call time), so a replay is the
same every run: the user wanders on a smooth closed path, turns to look about,
crouches now and then and dodges sideways. Heights and speeds are those of a
person (head at about 1.65 m standing, walking under 1 m/s, dodges of 0.35 m in
a quarter of a second).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sparring.server.motion import quat

STANDING_HEAD_M = 1.65
ROOM_HALF_M = 1.2  # the head stays within +-1.2 m of the room centre
_PERIOD_S = 40.0  # the whole path repeats after this long


def _smooth_pulse(
    t: NDArray[np.float64], period_s: float, at_s: float, width_s: float
) -> NDArray[np.float64]:
    """0..1..0 bumps of ``width_s`` every ``period_s`` (C1-smooth raised cosine)."""
    phase = np.mod(t - at_s, period_s)
    inside = phase < width_s
    return np.where(inside, 0.5 - 0.5 * np.cos(2 * np.pi * phase / width_s), 0.0)


def head_position_m(t_s: ArrayLike) -> NDArray[np.float64]:
    """``(..., 3)`` head position in the world (Y up) at times ``t_s`` (``(...)``)."""
    t = np.asarray(t_s, dtype=np.float64)
    w = 2 * np.pi / _PERIOD_S
    x = 0.9 * np.sin(w * t) + 0.25 * np.sin(3 * w * t + 0.5)
    z = 0.8 * np.sin(2 * w * t + 1.0) + 0.2 * np.cos(5 * w * t)
    dodge = 0.35 * (_smooth_pulse(t, 9.0, 4.0, 0.6) - _smooth_pulse(t, 13.0, 8.0, 0.6))
    crouch = 0.45 * _smooth_pulse(t, 17.0, 11.0, 2.0)
    bob = 0.015 * np.sin(2 * np.pi * 1.8 * t)
    y = STANDING_HEAD_M - crouch + bob
    pos = np.stack((x + dodge, y, z), axis=-1)
    pos[..., [0, 2]] = np.clip(pos[..., [0, 2]], -ROOM_HALF_M, ROOM_HALF_M)
    return pos


def head_orientation(t_s: ArrayLike) -> NDArray[np.float64]:
    """``(..., 4)`` head rotation (x,y,z,w): looking about, mostly towards the room centre."""
    t = np.asarray(t_s, dtype=np.float64)
    pos = head_position_m(t)
    to_centre = np.arctan2(-pos[..., 0], -pos[..., 2] + 1e-9)
    yaw = to_centre + 0.5 * np.sin(2 * np.pi * t / 7.0)
    pitch = 0.1 * np.sin(2 * np.pi * t / 5.0)
    return quat.mul(
        quat.yaw_rotation(yaw),
        quat.from_axis_angle(np.broadcast_to([1.0, 0, 0], (*t.shape, 3)), pitch),
    )


def head_pose(t_s: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Position ``(..., 3)`` in metres and rotation ``(..., 4)`` x,y,z,w at ``t_s``."""
    return head_position_m(t_s), head_orientation(t_s)
