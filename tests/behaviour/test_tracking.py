"""The head tracker's stated rules: teleports, stale timestamps, clock resets, two sources, loss."""

from __future__ import annotations

import numpy as np

from sparring.server.behaviour.tracking import CONFIRM_SAMPLES, HeadTracker
from sparring.server.config import TrackingConfig
from sparring.server.input.samples import PoseSample

Q = np.array([0.0, 0.0, 0.0, 1.0])


def sample(t: float, x: float, source: str = "osc", tracker_t: float | None = None) -> PoseSample:
    return PoseSample("head", t, np.array([x, 1.6, 0.0]), Q, source, tracker_t)


def test_follows_a_walking_head_and_reports_loss() -> None:
    tr = HeadTracker(TrackingConfig(lost_after_s=0.5))
    assert tr.is_lost(0.0)
    for i in range(10):
        assert tr.offer(sample(i / 100, i * 0.01))
    assert tr.state(0.1).tracking == "ok"
    assert np.allclose(tr.pos_m, [0.09, 1.6, 0.0])
    assert tr.state(0.7).tracking == "lost"


def test_a_teleport_is_rejected_until_confirmed() -> None:
    tr = HeadTracker(TrackingConfig(max_speed_m_s=6.0))
    tr.offer(sample(0.0, 0.0))
    # 3 m in 10 ms: 300 m/s, a glitch.
    assert not tr.offer(sample(0.01, 3.0))
    assert np.allclose(tr.pos_m[0], 0.0) and tr.rejected["teleport"] == 1
    # The tracker really re-acquired the head there: consistent samples win after a few.
    results = [tr.offer(sample(0.01 * (k + 2), 3.0)) for k in range(CONFIRM_SAMPLES)]
    assert results[-1] and np.allclose(tr.pos_m[0], 3.0)


def test_stale_and_repeated_tracker_times_are_dropped_but_a_clock_reset_is_not() -> None:
    tr = HeadTracker(TrackingConfig())
    assert tr.offer(sample(0.00, 0.00, "dtrack", tracker_t=86399.98))
    assert not tr.offer(sample(0.01, 0.01, "dtrack", tracker_t=86399.98))  # repeated
    assert not tr.offer(sample(0.02, 0.01, "dtrack", tracker_t=86399.90))  # out of order
    assert tr.rejected["stale"] == 2
    # Midnight: DTrack's ts restarts at 0. That is a new clock, not a stale sample.
    assert tr.offer(sample(0.03, 0.02, "dtrack", tracker_t=0.01))
    assert tr.offer(sample(0.04, 0.03, "dtrack", tracker_t=0.02))


def test_two_sources_for_one_body_the_one_in_use_stays() -> None:
    tr = HeadTracker(TrackingConfig(lost_after_s=0.5))
    tr.offer(sample(0.0, 0.0, "osc"))
    assert not tr.offer(sample(0.01, 0.05, "dtrack"))
    assert tr.offer(sample(0.02, 0.01, "osc"))
    assert tr.rejected["other_source"] == 1
    # The first source falls silent for more than half the loss time: the other takes over.
    assert tr.offer(sample(0.3, 0.02, "dtrack"))
    assert tr.source == "dtrack"


def test_after_a_long_dropout_any_place_is_accepted() -> None:
    tr = HeadTracker(TrackingConfig(lost_after_s=0.5))
    tr.offer(sample(0.0, 0.0))
    assert tr.offer(sample(10.0, 2.5))  # 10 s later, 2.5 m away: lost anyway, take it
