from __future__ import annotations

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
