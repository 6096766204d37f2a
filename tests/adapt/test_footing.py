"""Footing: a planted foot stays on its spot while the body moves, leaves it without a pop,
and steps back into the guard's stance."""

from __future__ import annotations

import numpy as np
import pytest

from sparring.server.adapt import footing
from sparring.server.motion import characters, legs, quat

SKEL = characters.library()["master"].skeleton
DT = 1 / 60


def _pose(x_m: float, above_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Knees bent, the balls ``above_m`` over their standing height."""
    lrot = quat.identity((SKEL.n_joints,))
    for side in legs.SIDES:
        lrot[SKEL.index(side + "UpLeg")] = quat.from_axis_angle(np.array([1.0, 0, 0]), -0.3)
        lrot[SKEL.index(side + "Leg")] = quat.from_axis_angle(np.array([1.0, 0, 0]), 0.6)
    low = _balls((np.array([0.0, 1.0, 0.0]), lrot))[0, 1]
    return np.array([x_m, 1.0 + footing.BALL_FLOOR_M - low + above_m, 0.0]), lrot


def _balls(pose: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    return legs.feet_now(legs.forward(SKEL, *pose), SKEL)[0]


def test_a_foot_planted_over_the_floor_comes_down_onto_it_where_it_is() -> None:
    """A clip's plant is detected as its foot comes down: held there, it would hover."""
    f, both = footing.Footing(), np.array([True, True])
    start = _balls(f.apply(SKEL, _pose(0.0, 0.015), both, 0.0, False))
    heights = []
    for k in range(1, int(footing.LAND_S / DT) + 3):
        held = _balls(f.apply(SKEL, _pose(0.0, 0.015), both, k * DT, False))
        np.testing.assert_allclose(held[:, [0, 2]], start[:, [0, 2]], atol=1e-9)
        heights.append(held[0, 1])
    assert heights[-1] == pytest.approx(footing.BALL_FLOOR_M, abs=1e-6)
    steps = -np.diff([start[0, 1], *heights])
    assert np.all(steps >= -1e-9) and steps.max() < 0.01  # down, never a jump


def test_a_planted_foot_holds_while_the_body_slides_under_it() -> None:
    f = footing.Footing()
    start = _balls(f.apply(SKEL, _pose(0.0), np.array([True, True]), 0.0, False))
    for k in range(1, 6):  # the clip slides the whole body 1 cm a tick
        held = _balls(f.apply(SKEL, _pose(0.01 * k), np.array([True, True]), k * DT, False))
        np.testing.assert_allclose(held, start, atol=1e-9)


def test_a_lifted_foot_joins_the_clip_without_a_jump() -> None:
    f = footing.Footing()
    f.apply(SKEL, _pose(0.0), np.array([True, True]), 0.0, False)
    f.apply(SKEL, _pose(0.04), np.array([True, True]), DT, False)  # held 4 cm behind
    prev, moves = _balls(f.apply(SKEL, _pose(0.04), np.array([False, True]), 2 * DT, False)), []
    for k in range(3, 3 + int(footing.RELEASE_S / DT) + 2):
        now = _balls(f.apply(SKEL, _pose(0.04), np.array([False, True]), k * DT, False))
        moves.append(np.linalg.norm(now[0] - prev[0]))
        prev = now
    np.testing.assert_allclose(prev[0], _balls(_pose(0.04))[0], atol=1e-9)  # on the clip
    assert max(moves) < 0.02 and sum(moves) > 0.035  # it went the 4 cm, in small steps


def test_out_of_stance_in_the_guard_takes_a_lifted_step() -> None:
    f = footing.Footing()
    f.apply(SKEL, _pose(0.0), np.array([True, True]), 0.0, True)
    heights, k = [], 1
    while k * DT < 2 * footing.SETTLE_S + 0.1:  # the guard now stands 10 cm to the side
        heights.append(_balls(f.apply(SKEL, _pose(0.1), np.array([True, True]), k * DT, True)))
        k += 1
    end = heights[-1]
    np.testing.assert_allclose(end, _balls(_pose(0.1)), atol=1e-9)  # both feet in stance
    lift = np.array(heights)[..., 1].max(axis=0) - end[:, 1]
    assert np.all(lift > 0.5 * footing.SETTLE_LIFT_M)  # each foot stepped, not slid
