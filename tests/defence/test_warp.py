"""The time-warp of a captured defence's approach (``defence.warp``) on a hand-made path."""

from __future__ import annotations

import numpy as np

from sparring.server.defence import warp

DT = 1 / 30


def _clip() -> np.ndarray:
    """One joint: still 10 frames, then 0.5 m up in 10 frames (the cover at frame 20),
    held 10 frames, down again in 10, still 10: ``(50, 1, 3)``."""
    up = 0.5 * (1 - np.cos(np.linspace(0, np.pi, 11))) / 2
    y = np.concatenate((np.zeros(10), up, np.full(9, 0.5), up[::-1][1:], np.zeros(10)))
    return np.stack((np.zeros_like(y), y, np.zeros_like(y)), axis=-1)[:, None, :]


def test_the_wait_is_dropped_and_the_approach_peaks_at_the_bound() -> None:
    g = _clip()
    steps = warp.lead_steps(g)
    assert warp.still_before(steps, 20) in (9, 10, 11)
    t_s = warp.first_guess_s(steps, warp.still_before(steps, 20), 20)
    w = warp.warp(steps, 20, t_s, DT, 1 / 120)
    assert w.source_frame[w.cover] == 20 and w.warped_s < 0.1 < w.approach_s
    y = np.interp(w.source_frame, np.arange(len(g)), g[:, 0, 1])
    speed = np.abs(np.diff(y[: w.cover + 1])) * 120
    assert 0.8 * warp.PEAK_M_S <= speed.max() <= warp.PEAK_M_S + 1e-6


def test_the_hold_then_the_return_at_its_own_speed_to_where_it_settles() -> None:
    steps = warp.lead_steps(_clip())
    w = warp.warp(steps, 20, 0.05, DT, 1 / 120)
    after = w.source_frame[w.cover :]
    held = round(warp.HOLD_S * 120)
    assert np.allclose(np.diff(after[: held + 1]), warp.HOLD_RATE / 4)  # 1/4 frame a tick
    assert 36 <= after[-1] <= 39  # settled: the return ends at frame 39, its last steps slow
    assert np.all(np.diff(w.source_frame) >= 0)


def test_the_approach_starts_where_the_key_joints_close_on_their_cover() -> None:
    """A wind-up (the gap growing) and the first 30 % of the way are left to the fade."""
    gap = np.array([0.4, 0.4, 0.45, 0.5, 0.4, 0.3, 0.2, 0.1, 0.0])
    k = warp.closing_from(gap, 8, 0)
    assert k == 5  # closing from frame 3 (0.5 m); 0.3 m <= 0.7 * 0.5 m left at frame 5
    assert warp.closing_from(gap, 8, 6) == 7  # the run cut at the given start: 0.1 <= 0.14
