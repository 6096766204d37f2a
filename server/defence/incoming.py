"""Incoming strikes: a tracked hand (or foot) on its way to the fighter's head or trunk.

The rule, judged on every accepted sample of a limb (``assess`` of a ``LimbNow``), with
the fighter's targets as they are shown now:

- Velocity: the least-squares slope of the limb's samples over the last ``WINDOW_S``
  (3-4 samples at 120 Hz: about 10 ms of lag), minus the user's body motion at the limb
  (``body_velocity``: the head's velocity and its turning about the vertical, over the
  same window), so walking, leaning in or turning to face the fighter with the hands up
  is not a strike.
- Aim: the straight path from where the limb is along that velocity passes within
  ``AIM_RADIUS_M`` of a target (the fighter's head or its trunk, the nearer if both),
  ahead of the limb: a punch from the chin down at the belly passes near the head too.
- Closing: the limb closes on that target at ``MIN_CLOSING_M_S`` or more, from closer
  than ``MAX_RANGE_M``; the predicted time to contact is distance over closing speed
  (an upper bound: a punch still accelerates).
- Or near and fast: a hook starts sideways, so its straight path misses the head by
  30-40 cm until the last 50 ms. A limb within ``NEAR_M`` of a target, moving at
  ``NEAR_SPEED_M_S`` or more and closing at ``NEAR_CLOSING_M_S`` or more is on its way
  too; unless its straight path passes within ``AIM_RADIUS_M`` (a straight punch seen
  early), it is curved, and its path is taken to end on the target (``heading_m_s``).

Once a limb is judged incoming it stays so (``IncomingWatch``) until its closing speed
falls under ``RELEASE_M_S``, and is not judged again for ``REFRACTORY_S``, so one punch
is one detection. With minimum-jerk hands at
4-10 m/s (tests/defence/test_incoming.py, 120 Hz) straight punches are seen 17-50 ms after
their onset (0.2 m/s) and the synthetic attacker's jabs, crosses and hooks within 50 ms.
The price of the near-and-fast rule: a hand moved briskly towards the fighter's head from
close by (a feint) is taken for a strike, and defended.

Pure: arrays in, a ``Threat`` or None out; times are the server's seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import quat

WINDOW_S = 0.026
MIN_CLOSING_M_S = 1.2
AIM_RADIUS_M = 0.3
MAX_RANGE_M = 1.2
RELEASE_M_S = 0.5
REFRACTORY_S = 0.15  # after a release: a hand coming back off a blow is no new strike
NEAR_M = 0.7
NEAR_SPEED_M_S = 1.0  # a 4 m/s hook is at 1.1 m/s 40 ms after its onset
NEAR_CLOSING_M_S = 0.5
TARGETS = ("head", "trunk")


@dataclass(frozen=True, eq=False)
class Threat:
    """A limb judged on its way to ``target``.

    t_s: time of the sample that decided it. pos_m, vel_m_s: ``(3,)`` the limb's place and
    velocity relative to the user's body. heading_m_s: ``(3,)`` the velocity along the
    path it is expected to take (its own when straight; towards the target when near and
    fast). aim_m: ``(3,)`` that path's point nearest the target; miss_m: that distance.
    time_to_contact_s: distance / closing speed. curved: judged near and fast.
    """

    limb: str
    target: str
    t_s: float
    pos_m: NDArray[np.float64]
    vel_m_s: NDArray[np.float64]
    aim_m: NDArray[np.float64]
    miss_m: float
    closing_m_s: float
    time_to_contact_s: float
    heading_m_s: NDArray[np.float64]
    curved: bool = False


def velocity(t_s: NDArray[np.float64], pos_m: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(3,)`` least-squares velocity (m/s) of samples at ``t_s`` ``(k,)``, ``pos_m`` ``(k, 3)``.

    Zero with fewer than two samples or no time between them.
    """
    if len(t_s) < 2:
        return np.zeros(3)
    dt = t_s - t_s.mean()
    den = float(dt @ dt)
    return np.zeros(3) if den <= 0.0 else (dt @ (pos_m - pos_m.mean(axis=0))) / den


@dataclass(frozen=True, eq=False)
class LimbNow:
    """A limb's newest sample: at ``t_s``, ``pos_m`` ``(3,)``, moving at ``vel_m_s`` ``(3,)``
    relative to the user's body."""

    limb: str
    t_s: float
    pos_m: NDArray[np.float64]
    vel_m_s: NDArray[np.float64]


def rate(t_s: NDArray[np.float64], values: NDArray[np.float64]) -> float:
    """Least-squares slope of ``values`` ``(k,)`` over ``t_s`` ``(k,)``; 0 under 2 samples."""
    return float(velocity(t_s, np.column_stack((values, values, values)))[0])


def body_velocity(
    at_m: NDArray[np.float64],
    head_m: NDArray[np.float64],
    head_vel_m_s: NDArray[np.float64],
    yaw_rate_rad_s: float,
) -> NDArray[np.float64]:
    """``(3,)`` the velocity a point ``at_m`` would have carried by the user's body: the
    head's velocity plus its turn about the vertical through the head (m/s)."""
    omega = np.array([0.0, yaw_rate_rad_s, 0.0])
    return head_vel_m_s + quat.cross(omega, at_m - head_m)


def assess(now: LimbNow, targets_m: NDArray[np.float64]) -> Threat | None:
    """The threat of a limb to the fighter's targets ``targets_m`` ``(2, 3)`` (head, trunk)."""
    straight = _straight(now, targets_m)
    speed = float(np.linalg.norm(now.vel_m_s))
    return straight if straight is not None else _near_and_fast(now, speed, targets_m)


def _straight(now: LimbNow, targets_m: NDArray[np.float64]) -> Threat | None:
    """The target whose straight path the limb is on, nearest to it if several are."""
    speed = float(np.linalg.norm(now.vel_m_s))
    if speed < MIN_CLOSING_M_S:
        return None
    best: Threat | None = None
    for name, target in zip(TARGETS, targets_m, strict=True):
        distance, closing = _closing(now, target)
        if closing < MIN_CLOSING_M_S or distance > MAX_RANGE_M:
            continue
        aim, miss = _aim(now, target, speed)
        if miss <= AIM_RADIUS_M and (best is None or miss < best.miss_m):
            best = Threat(now.limb, name, now.t_s, now.pos_m, now.vel_m_s, aim, miss, closing,
                          distance / closing, now.vel_m_s)  # fmt: skip
    return best


def _closing(now: LimbNow, target: NDArray[np.float64]) -> tuple[float, float]:
    """The limb's distance to ``target`` (m) and its closing speed on it (m/s)."""
    distance = float(np.linalg.norm(target - now.pos_m))
    return distance, float((target - now.pos_m) @ now.vel_m_s) / max(distance, 1e-9)


def _aim(
    now: LimbNow, target: NDArray[np.float64], speed: float
) -> tuple[NDArray[np.float64], float]:
    """``(3,)`` the straight path's point nearest ``target``, and how far it passes (m)."""
    along = float((target - now.pos_m) @ now.vel_m_s) / speed**2  # seconds to that point
    aim = now.pos_m + along * now.vel_m_s
    return aim, float(np.linalg.norm(target - aim))


def _near_and_fast(now: LimbNow, speed: float, targets_m: NDArray[np.float64]) -> Threat | None:
    if speed < NEAR_SPEED_M_S:
        return None
    for name, target in zip(TARGETS, targets_m, strict=True):
        distance, closing = _closing(now, target)
        if distance <= NEAR_M and closing >= NEAR_CLOSING_M_S:
            aim, miss = _aim(now, target, speed)
            if miss <= AIM_RADIUS_M:  # straight, seen early
                return Threat(now.limb, name, now.t_s, now.pos_m, now.vel_m_s, aim, miss,
                              closing, distance / closing, now.vel_m_s)  # fmt: skip
            heading = speed * (target - now.pos_m) / max(distance, 1e-9)
            return Threat(now.limb, name, now.t_s, now.pos_m, now.vel_m_s, target.copy(), 0.0,
                          closing, distance / closing, heading, curved=True)  # fmt: skip
    return None


def closing_speed(
    pos_m: NDArray[np.float64], vel_m_s: NDArray[np.float64], targets_m: NDArray[np.float64]
) -> float:
    """The fastest a limb closes on any of the targets ``(K, 3)``, m/s (negative: leaving)."""
    to = targets_m - pos_m
    dist = np.maximum(np.linalg.norm(to, axis=-1), 1e-9)
    return float(np.max((to @ vel_m_s) / dist))


class IncomingWatch:
    """Which limbs are on their way now; one detection per strike."""

    def __init__(self) -> None:
        self.active: dict[str, Threat] = {}
        self._released_s: dict[str, float] = {}

    def update(self, now: LimbNow, targets_m: NDArray[np.float64]) -> Threat | None:
        """The new threat this sample starts, or None (none, or the same strike goes on)."""
        if now.limb in self.active:
            if closing_speed(now.pos_m, now.vel_m_s, targets_m) < RELEASE_M_S:
                del self.active[now.limb]
                self._released_s[now.limb] = now.t_s
            return None
        if now.t_s - self._released_s.get(now.limb, -np.inf) < REFRACTORY_S:
            return None
        threat = assess(now, targets_m)
        if threat is not None:
            self.active[now.limb] = threat
        return threat
