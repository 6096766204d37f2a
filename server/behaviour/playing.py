"""The clip a fighter is playing, placed in the world: where, facing where, how fast, how far.

A clip (guard, step, strike, defence) is played in the root frame it started from
(``origin_m``, ``yaw0_rad``), at ``rate`` clip seconds per second; a step turns to
``yaw1_rad`` over its first ``STEP_TURN_SHARE``, and a forward or backward step may be
``stretch`` times as long as its clip on the floor (``behaviour.stepping``). Pure state;
time is passed in.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from sparring.server.behaviour import locomotion
from sparring.server.behaviour.clips import root_travel_m
from sparring.server.behaviour.strike import StrikePlan
from sparring.server.motion import quat, sampling
from sparring.server.motion.motion import Motion

STEP_TURN_SHARE = 0.4  # a step turns the body in its first 40 %: over all of it, facing lagged


@dataclass
class Playing:
    kind: str  # guard | step | strike | defence
    motion: Motion  # on the current character, in the root frame at ``origin_m``/``yaw0``
    start_s: float
    origin_m: NDArray[np.float64]
    yaw0_rad: float
    yaw1_rad: float
    plan: StrikePlan | None = None
    contact_done: bool = False
    rate: float = 1.0  # clip seconds per second (a step hurried after a user moving off)
    stretch: float | None = None  # a forward or backward step's length over its clip's
    _travel: tuple[float, NDArray[np.float64]] | None = field(default=None, repr=False)

    def k(self) -> float:
        """How much longer than its clip the root's path on the floor is."""
        return 1.0 if self.stretch is None else self.stretch

    def restretch(self, now_s: float, stretch: float) -> None:
        """Go on ``stretch`` times as far as the clip from where the root is now (no jump)."""
        roots = self.motion.root_pos_m
        f = min(max(self.t(now_s) / self.motion.frame_time_s, 0.0), roots.shape[0] - 1.0)
        i = min(int(f), roots.shape[0] - 2) if roots.shape[0] > 1 else 0
        a = f - i
        floor = ((1.0 - a) * roots[i] + a * roots[min(i + 1, roots.shape[0] - 1)]) * [1, 0, 1]
        turn = quat.yaw_rotation(self.yaw0_rad)
        self.origin_m = self.origin_m + quat.apply(turn, (self.k() - stretch) * floor)
        self.stretch = stretch

    def t(self, now_s: float) -> float:
        """Time into the clip (its own seconds)."""
        return (now_s - self.start_s) * self.rate

    def set_rate(self, now_s: float, rate: float) -> None:
        """Play on at ``rate`` from where the clip is now (no jump in its time)."""
        self.start_s = now_s - self.t(now_s) / rate
        self.rate = rate

    def done(self, now_s: float) -> bool:
        return (
            self.kind != "guard"
            and self.t(now_s) >= self.motion.duration_s - self.motion.frame_time_s
        )

    def yaw(self, now_s: float) -> float:
        share = max(STEP_TURN_SHARE * self.motion.duration_s, 1e-6)
        u = float(sampling.smoothstep(self.t(now_s) / share))
        return self.yaw0_rad + u * locomotion.wrap_rad(self.yaw1_rad - self.yaw0_rad)

    def travel_m(self) -> NDArray[np.float64]:
        """``(3,)`` the clip's floor travel in the world (unstretched); cached, as it is asked
        every tick of a step and changes only with the start's facing."""
        if self._travel is None or self._travel[0] != self.yaw0_rad:
            turn = quat.yaw_rotation(self.yaw0_rad)
            self._travel = (self.yaw0_rad, quat.apply(turn, root_travel_m(self.motion)))
        return self._travel[1]

    def end_m(self) -> NDArray[np.float64]:
        """``(3,)`` where the clip leaves the fighter's root: its travel from ``origin_m``."""
        return self.origin_m + self.k() * self.travel_m()
