from __future__ import annotations

import itertools

import numpy as np
import pytest

from sparring.server.behaviour import locomotion as lo


def test_heading_convention_plus_x_is_the_fighters_left() -> None:
    assert lo.heading_to(np.zeros(3), np.array([0.0, 0, 1])) == pytest.approx(0.0)
    assert lo.heading_to(np.zeros(3), np.array([1.0, 0, 0])) == pytest.approx(np.pi / 2)
    assert lo.wrap_rad(3 * np.pi) == pytest.approx(np.pi)
    assert lo.wrap_rad(-3 * np.pi / 2) == pytest.approx(np.pi / 2)


@pytest.mark.parametrize(
    ("head", "step"),
    [
        ((0.0, 1.6, 2.0), "step-forward"),  # far away in front
        ((0.0, 1.6, 0.3), "step-back"),  # too close
        ((0.0, 1.6, 0.8), None),  # in the band, in front
        ((0.6, 1.6, 0.5), "step-left"),  # in the band but off to the fighter's left (+X)
        ((-0.6, 1.6, 0.5), "step-right"),
    ],
)
def test_choose_step(head: tuple[float, float, float], step: str | None) -> None:
    choice = lo.choose_step(np.zeros(3), 0.0, np.array(head), height_m=1.75)
    assert choice.step == step
    assert choice.yaw_rad == pytest.approx(np.arctan2(head[0], head[2]) if step else 0.0)


def test_band_scales_with_height() -> None:
    near_small, far_small = lo.band_m(1.45)
    near_big, far_big = lo.band_m(2.0)
    assert near_small < near_big and far_small < far_big


def test_start_two_metres_in_front_of_the_user_facing_them() -> None:
    head = np.array([1.0, 1.6, 0.0])
    root, yaw = lo.start_pose(head)
    assert np.hypot(*(root - head)[[0, 2]]) == pytest.approx(lo.START_DISTANCE_M)
    assert root[1] == 0.0
    assert lo.heading_to(root, head) == pytest.approx(yaw)


@pytest.mark.parametrize(
    ("head_z", "rate"),
    [
        (0.8, None),  # in the band (1.75 m: 0.63-1.015 m): no step
        (1.016, lo.MIN_STEP_RATE),  # just out: the least hurried step
        (1.015 + 0.5 * (1.015 - 0.63), lo.MAX_STEP_RATE),  # half a band out: the most
        (3.0, lo.MAX_STEP_RATE),  # further: no faster
    ],
)
def test_steps_are_hurried_the_further_out_of_the_band(head_z: float, rate: float | None) -> None:
    choice = lo.choose_step(np.zeros(3), 0.0, np.array([0.0, 1.6, head_z]), height_m=1.75)
    if rate is None:
        assert choice.step is None
    else:
        assert choice.step == "step-forward"
        assert choice.rate == pytest.approx(rate, abs=0.01)


def test_step_rate_is_bounded_and_monotonic() -> None:
    rates = [lo.step_rate(u) for u in np.linspace(-1.0, 2.0, 31)]
    assert min(rates) == lo.MIN_STEP_RATE and max(rates) == lo.MAX_STEP_RATE
    assert all(b >= a for a, b in itertools.pairwise(rates))


def test_head_lead_learns_a_walk_and_forgets_it_after_a_gap() -> None:
    lead = lo.HeadLead()
    for k in range(120):  # 1 s at 120 Hz, walking +X at 0.5 m/s, bobbing up and down
        t = k / 120
        lead.update(t, np.array([0.5 * t, 1.6 + 0.02 * np.sin(9 * t), 0.0]))
    np.testing.assert_allclose(lead.velocity_m_s, [0.5, 0.0, 0.0], atol=0.01)  # floor only
    lead.update(3.0, np.array([2.0, 1.6, 0.0]))  # 2 s without the head: no made-up speed
    np.testing.assert_array_equal(lead.velocity_m_s, np.zeros(3))
