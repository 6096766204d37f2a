"""The user's hands and feet as the fighter sees them: trusted poses and a short history.

Each limb in ``TRACKED_BODIES`` (all but the head) goes through the same rules as the
head (``tracking.HeadTracker``: teleports, stale clocks, two sources, lost), except that
a jump is a teleport only above ``max_limb_speed_m_s``: a punching hand peaks near
10 m/s, ten times a walking head. Accepted samples are also kept in a ring of the last
``HISTORY`` (time s, position m): incoming strikes are judged from every sample the
tracker sent, not only from the ones a tick happens to see.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sparring.server.behaviour.tracking import HeadState, HeadTracker
from sparring.server.config import TRACKED_BODIES, TrackingConfig
from sparring.server.input.samples import PoseSample

LIMBS = tuple(b for b in TRACKED_BODIES if b != "head")
HISTORY = 64  # about half a second at 120 Hz


class LimbHistory:
    """The last ``HISTORY`` accepted samples of one body: times (s), positions (m) and
    headings (yaw about +Y of the body's +Z, rad: the head's turning is the body's)."""

    def __init__(self) -> None:
        self._t_s = np.zeros(HISTORY)
        self._pos_m = np.zeros((HISTORY, 3))
        self._yaw_rad = np.zeros(HISTORY)
        self._n = 0

    def push(self, t_s: float, pos_m: NDArray[np.float64], yaw_rad: float = 0.0) -> None:
        i = self._n % HISTORY
        self._t_s[i] = t_s
        self._pos_m[i] = pos_m
        self._yaw_rad[i] = yaw_rad
        self._n += 1

    def recent_yaw(self, since_s: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Times ``(k,)`` and unwrapped headings ``(k,)`` (rad) at or after ``since_s``."""
        order = self._order()
        t, yaw = self._t_s[order], np.unwrap(self._yaw_rad[order])
        keep = t >= since_s
        return t[keep], yaw[keep]

    def _order(self) -> NDArray[np.int64]:
        n = min(self._n, HISTORY)
        return np.arange(self._n - n, self._n) % HISTORY

    def recent(self, since_s: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Samples at or after ``since_s``, oldest first: times ``(k,)``, positions ``(k, 3)``."""
        order = self._order()
        t, pos = self._t_s[order], self._pos_m[order]
        keep = t >= since_s
        return t[keep], pos[keep]


class TrackedLimbs:
    """Every limb's tracker and history; a limb appears once its first sample is accepted."""

    def __init__(self, cfg: TrackingConfig) -> None:
        self.cfg = cfg
        self.trackers: dict[str, HeadTracker] = {}
        self.history: dict[str, LimbHistory] = {}

    def offer(self, s: PoseSample) -> bool:
        """Consider one sample of a limb (``s.body`` in ``LIMBS``); True if accepted."""
        if s.body not in LIMBS:
            return False
        tracker = self.trackers.get(s.body)
        if tracker is None:
            tracker = self.trackers[s.body] = HeadTracker(self.cfg, self.cfg.max_limb_speed_m_s)
            self.history[s.body] = LimbHistory()
        if not tracker.offer(s):
            return False
        self.history[s.body].push(s.t_s, s.pos_m)
        return True

    def state(self, now_s: float) -> dict[str, HeadState]:
        return {name: t.state(now_s) for name, t in sorted(self.trackers.items())}

    def rejected(self) -> dict[str, int]:
        """Rejects by reason, summed over the limbs."""
        total: dict[str, int] = {}
        for t in self.trackers.values():
            for reason, n in t.rejected.items():
                total[reason] = total.get(reason, 0) + n
        return total
