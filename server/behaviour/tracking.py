"""A tracked body (the head, a hand) as the fighter sees it: one trusted pose from noisy samples.

Rules (stated, so a glitching tracker has a known effect):
- Teleports: a sample implying a head speed above ``max_speed_m_s`` from the last
  accepted pose is rejected, unless ``CONFIRM_SAMPLES`` samples in a row agree with
  each other on the new place (the tracker re-acquired the body elsewhere), or the
  head was lost anyway.
- Tracker timestamps that go back or repeat are stale and dropped, except a jump
  back of more than ``CLOCK_RESET_S`` (a tracker clock reset, e.g. DTrack's ``ts`` at
  midnight), which re-bases the clock.
- Two sources for one body: the one in use stays in use; another takes over only
  when the first has been silent for half of ``lost_after_s``.
- Lost: no accepted sample for ``lost_after_s``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.config import TrackingConfig
from sparring.server.input.samples import PoseSample

CONFIRM_SAMPLES = 3
CLOCK_RESET_S = 60.0
_AGREE_M = 0.05


@dataclass(frozen=True)
class HeadState:
    """The trusted head: position ``(3,)`` m and rotation ``(4,)`` x,y,z,w, world frame."""

    pos_m: NDArray[np.float64] | None
    quat: NDArray[np.float64] | None
    last_s: float | None  # server time of the last accepted sample
    tracking: str  # "ok" or "lost"


class HeadTracker:
    """Accepts or rejects head samples; answers where the head is and whether it is tracked."""

    def __init__(self, cfg: TrackingConfig, max_speed_m_s: float | None = None) -> None:
        """max_speed_m_s: faster jumps are teleports (default: the head's, cfg.max_speed_m_s)."""
        self.cfg = cfg
        self.max_speed_m_s = cfg.max_speed_m_s if max_speed_m_s is None else max_speed_m_s
        self.pos_m: NDArray[np.float64] | None = None
        self.quat: NDArray[np.float64] | None = None
        self.last_s: float | None = None
        self.source: str | None = None
        self.tracker_time_s: float | None = None
        self._candidates: list[PoseSample] = []
        self.rejected: dict[str, int] = {"teleport": 0, "stale": 0, "other_source": 0}

    def is_lost(self, now_s: float) -> bool:
        return self.last_s is None or now_s - self.last_s > self.cfg.lost_after_s

    def state(self, now_s: float) -> HeadState:
        return HeadState(
            self.pos_m, self.quat, self.last_s, "lost" if self.is_lost(now_s) else "ok"
        )

    def offer(self, s: PoseSample) -> bool:
        """Consider one sample (server time ``s.t_s``); True if it became the head."""
        if not self._source_ok(s) or not self._time_ok(s):
            return False
        jumped = self.pos_m is not None and not self.is_lost(s.t_s) and self._is_teleport(s)
        if jumped and not self._confirmed(s):
            self.rejected["teleport"] += 1
            return False
        self._accept(s)
        return True

    def _source_ok(self, s: PoseSample) -> bool:
        if self.source is None or s.source == self.source or self.last_s is None:
            return True
        if s.t_s - self.last_s > 0.5 * self.cfg.lost_after_s:
            self.tracker_time_s = None  # another clock from now on
            return True
        self.rejected["other_source"] += 1
        return False

    def _time_ok(self, s: PoseSample) -> bool:
        if s.tracker_time_s is None or self.tracker_time_s is None or s.source != self.source:
            return True
        back = self.tracker_time_s - s.tracker_time_s
        if back >= 0.0 and back < CLOCK_RESET_S:
            self.rejected["stale"] += 1
            return False
        return True

    def _is_teleport(self, s: PoseSample) -> bool:
        assert self.pos_m is not None and self.last_s is not None
        dt = max(s.t_s - self.last_s, 1e-3)
        return bool(np.linalg.norm(s.pos_m - self.pos_m) / dt > self.max_speed_m_s)

    def _confirmed(self, s: PoseSample) -> bool:
        if self._candidates and np.linalg.norm(s.pos_m - self._candidates[-1].pos_m) > _AGREE_M:
            self._candidates.clear()
        self._candidates.append(s)
        return len(self._candidates) >= CONFIRM_SAMPLES

    def _accept(self, s: PoseSample) -> None:
        self._candidates.clear()
        self.pos_m = np.array(s.pos_m)
        self.quat = np.array(s.quat)
        self.last_s = s.t_s
        self.source = s.source
        if s.tracker_time_s is not None:
            self.tracker_time_s = s.tracker_time_s
