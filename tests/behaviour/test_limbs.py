"""The user's hands: their own teleport speed, a history in order, lost like the head."""

from __future__ import annotations

import numpy as np

from sparring.server.behaviour.limbs import HISTORY, TrackedLimbs
from sparring.server.config import TrackingConfig
from sparring.server.input.samples import PoseSample

Q = np.array([0.0, 0.0, 0.0, 1.0])


def _hand(t_s: float, x_m: float, body: str = "hand_right") -> PoseSample:
    return PoseSample(body, t_s, np.array([x_m, 1.4, 1.0]), Q, "osc")


def test_a_punch_fast_for_a_head_is_kept_for_a_hand() -> None:
    limbs = TrackedLimbs(TrackingConfig(max_speed_m_s=6.0, max_limb_speed_m_s=25.0))
    dt = 1 / 120
    xs = 0.1 * np.arange(6)  # 12 m/s: a fast punch, a teleport for a head
    assert all(limbs.offer(_hand(i * dt, x)) for i, x in enumerate(xs))
    assert not limbs.offer(_hand(6 * dt, 5.0))  # 590 m/s: a glitch
    assert limbs.rejected()["teleport"] == 1


def test_the_history_keeps_the_last_samples_oldest_first() -> None:
    limbs = TrackedLimbs(TrackingConfig())
    n = HISTORY + 10
    for i in range(n):
        limbs.offer(_hand(i * 0.01, 0.001 * i))
    t, pos = limbs.history["hand_right"].recent(0.0)
    assert t.shape == (HISTORY,) and pos.shape == (HISTORY, 3)
    np.testing.assert_allclose(t, 0.01 * np.arange(n - HISTORY, n))
    np.testing.assert_allclose(pos[:, 0], 0.001 * np.arange(n - HISTORY, n))
    t_late, _ = limbs.history["hand_right"].recent(0.01 * (n - 3))
    assert len(t_late) == 3


def test_only_limbs_are_taken_and_each_is_lost_on_its_own() -> None:
    limbs = TrackedLimbs(TrackingConfig(lost_after_s=0.5))
    assert not limbs.offer(_hand(0.0, 0.0, "head"))
    assert not limbs.offer(_hand(0.0, 0.0, "elbow"))
    limbs.offer(_hand(0.0, 0.0, "hand_left"))
    limbs.offer(_hand(0.4, 0.0, "hand_right"))
    state = limbs.state(0.7)
    assert list(state) == ["hand_left", "hand_right"]
    assert (state["hand_left"].tracking, state["hand_right"].tracking) == ("lost", "ok")
