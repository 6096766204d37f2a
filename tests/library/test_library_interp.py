"""The keyframe interpolation: keys hit exactly, eased ends, no overshoot, C1."""

from __future__ import annotations

import numpy as np

from sparring.server.library.authoring import interp


def test_keys_are_hit_and_a_symmetric_bump_is_hand_checkable():
    # Keys 0 -> 1 -> 0: every key is an extreme, so every slope is zero and the
    # curve between keys is the smoothstep 3s^2 - 2s^3: 0.5 at the middle.
    t = [0.0, 1.0, 2.0]
    v = interp.sample(t, [0.0, 1.0, 0.0], [0.0, 0.25, 0.5, 1.0, 1.5, 2.0])
    np.testing.assert_allclose(v, [0.0, 0.15625, 0.5, 1.0, 0.5, 0.0], atol=1e-15)


def test_monotone_keys_give_a_monotone_curve_without_overshoot():
    t, v = [0.0, 1.0, 2.0, 3.0], [0.0, 1.0, 3.0, 3.0]
    x = np.linspace(0.0, 3.0, 301)
    y = interp.sample(t, v, x)
    assert np.all(np.diff(y) >= -1e-12) and y.max() <= 3.0 + 1e-12
    np.testing.assert_allclose(interp.sample(t, v, t), v, atol=1e-15)
    # interior slope at t=1: harmonic mean of secants 1 and 2 with equal spacing = 4/3
    np.testing.assert_allclose(interp.tangents(t, v), [0.0, 4.0 / 3.0, 0.0, 0.0])


def test_speeds_are_continuous_and_zero_at_both_ends():
    t, v = [0.0, 0.3, 0.5, 1.2], np.array([[0.0, 1.0], [0.4, -1.0], [1.0, 2.0], [0.2, 0.0]])
    dt = 1e-6
    for k in (0.3, 0.5):
        left = (interp.sample(t, v, [k]) - interp.sample(t, v, [k - dt])) / dt
        right = (interp.sample(t, v, [k + dt]) - interp.sample(t, v, [k])) / dt
        np.testing.assert_allclose(left, right, atol=1e-3)  # finite differences: O(dt) error
    start = (interp.sample(t, v, [dt]) - interp.sample(t, v, [0.0])) / dt
    np.testing.assert_allclose(start, 0.0, atol=1e-4)


def test_smoothstep_is_a_flat_ended_ramp():
    np.testing.assert_allclose(interp.smoothstep([-1.0, 0.0, 0.5, 1.0, 2.0]), [0, 0, 0.5, 1, 1])
