"""Foot contacts of a capture (``adapt.feet``): each foot on its own floor, on its ball,
and the strike's support foot held except where the performer steps on it."""

from __future__ import annotations

import numpy as np
import pytest

from sparring.server.adapt import feet

DT_S = 1 / 30


def _balls(left_y: list[float], right_y: list[float], left_z: list[float] | None = None):
    """``(F, 2, 3)`` balls of the feet: heights given, the left foot moving along ``left_z``."""
    n = len(left_y)
    out = np.zeros((n, 2, 3))
    out[:, 0, 0], out[:, 1, 0] = 0.1, -0.1
    out[:, 0, 1], out[:, 1, 1] = left_y, right_y
    out[:, 0, 2] = left_z if left_z is not None else 0.0
    return out


def test_a_foot_resting_higher_than_the_other_is_planted_on_its_own_floor() -> None:
    # accad-male2's push kicks: the left ball of the foot rests 4.5 cm above the right's.
    planted = feet.detect(_balls([0.047] * 10, [0.003] * 10), DT_S)
    assert planted.all()


def test_a_foot_never_put_down_is_not_planted_at_its_lowest() -> None:
    planted = feet.detect(_balls([0.30] * 10, [0.003] * 10), DT_S)
    assert not planted[:, 0].any() and planted[:, 1].all()


@pytest.mark.parametrize(
    ("height_m", "speed_m_s", "planted"),
    [
        (0.07, 0.0, True),  # still on its ball, the heel up: a front kick's support
        (0.07, 1.0, False),  # as high and moving: a skip
        (0.02, 0.2, True),  # flat and slow
        (0.12, 0.0, False),  # held in the air
    ],
)
def test_on_the_ball_a_still_foot_is_planted(height_m: float, speed_m_s: float,
                                             planted: bool) -> None:  # fmt: skip
    z = list(np.arange(12) * speed_m_s * DT_S)
    left = [0.0] * 3 + [height_m] * 6 + [0.0] * 3
    got = feet.detect(_balls(left, [0.0] * 12, z), DT_S)
    assert bool(got[4:8, 0].all()) is planted


@pytest.mark.parametrize(
    ("moved_m", "held"),
    [
        (0.02, True),  # a lift in place (the capture's jitter or a heel raise): held
        (0.10, False),  # the performer hopped 10 cm forward on it: the lift stays
    ],
)
def test_the_support_foot_is_held_unless_the_capture_steps_on_it(moved_m: float,
                                                                   held: bool) -> None:  # fmt: skip
    planted = np.ones((12, 2), dtype=bool)
    planted[4:8, 1] = False
    free = np.zeros((12, 2, 3))
    free[6:, 1, 2] = moved_m  # the right foot lands moved_m from where it left
    got = feet.hold_support(planted, free, 1, 0, 11)
    assert bool(got[4:8, 1].all()) is held
    assert got[:, 0].all() and got[:4, 1].all() and got[8:, 1].all()


def test_a_lift_outside_the_window_is_not_held() -> None:
    planted = np.ones((12, 2), dtype=bool)
    planted[1:3, 1] = False
    got = feet.hold_support(planted, np.zeros((12, 2, 3)), 1, 4, 11)
    assert not got[1:3, 1].any()


def test_a_planted_foot_turning_on_its_heel_keeps_the_heel_and_moves_the_ball() -> None:
    """Toes up, a foot turning 40 degrees about its heel (the free ball swinging round a
    still heel, ACCAD's rear foot rocking in a hook): the planned ball follows the swing
    so the heel stays; the same motion on the ball (``on_heel`` false) holds the ball."""
    n, r = 12, 0.13
    yaw = np.linspace(0.0, np.deg2rad(40.0), n)
    heel = np.zeros((n, 2, 3))
    heel[:, 1, 0] = -0.3
    ball = heel + np.stack([r * np.sin(yaw), np.full(n, 0.04), r * np.cos(yaw)], -1)[:, None]
    planted = np.ones((n, 2), bool)
    on_heel = np.zeros((n, 2), bool)
    on_heel[:, 0] = True
    got = feet.plan(ball, planted, heel_m=heel, on_heel=on_heel).pos_m
    np.testing.assert_allclose(got[:, 0, [0, 2]], ball[:, 0, [0, 2]], atol=1e-12)  # heel still
    np.testing.assert_allclose(got[:, 1], np.broadcast_to(ball[0, 1], (n, 3)), atol=1e-12)
    planted[8:, 0] = False  # lifted after frame 7: easing off where the turn left it
    got = feet.plan(ball, planted, heel_m=heel, on_heel=on_heel).pos_m
    np.testing.assert_allclose(got[8:10, 0, [0, 2]], np.broadcast_to(ball[7, 0, [0, 2]], (2, 2)),
                               atol=1e-12)  # fmt: skip


def test_a_foot_pitched_toes_up_is_on_its_heel() -> None:
    from sparring.server.adapt import body as bd
    from sparring.server.motion import characters

    body = bd.body_of(characters.library()["master"].skeleton)
    flat = -bd.rest_dirs()[bd.TOE_BASES, 1] * body.bone_m[bd.TOE_BASES]
    g = np.zeros((3, bd.J, 3))
    g[:, bd.FEET, 1] = 0.08
    g[:, bd.TOE_BASES, 1] = 0.08 - flat * np.array([[1.0], [0.5], [1.2]])  # flat, up, down
    assert feet.heel_pivots(g, body).tolist() == [[False, False], [True, True], [False, False]]


def test_a_short_lift_that_lands_elsewhere_is_a_step_not_jitter() -> None:
    """Two frames up: back where it left (jitter, closed), or 12 cm on (a quick step, kept
    open: ACCAD's Male2_G15_RoundhouseBodyRight steps its support foot so)."""
    y = [0.003] * 4 + [0.2, 0.2] + [0.003] * 4
    back = feet.detect(_balls(y, [0.003] * 10), DT_S)
    on = feet.detect(_balls(y, [0.003] * 10, [0.0] * 5 + [0.12] * 5), DT_S)
    assert back[:, 0].all()
    assert on[:, 0].tolist() == [True] * 4 + [False] * 2 + [True] * 4
