"""The step rules on hand-made input (``behaviour.stepping``); the played steps are read as
a body in ``test_steps``."""

from __future__ import annotations

import numpy as np
import pytest

from sparring.bench.live import library
from sparring.server.behaviour import stepping
from sparring.server.behaviour.clips import anchored
from sparring.server.behaviour.playing import Playing

STEP = anchored(library().clips["step-forward"].motion)  # 0.3 m along +Z on the actor
GUARD = anchored(library().clips["guard"].motion)


def _step(stretch: float | None = 1.0, t_share: float = 0.0) -> Playing:
    start = -t_share * STEP.duration_s
    return Playing("step", STEP, start, np.zeros(3), 0.0, 0.0, stretch=stretch)


@pytest.mark.parametrize(
    ("length_m", "stretch"),
    [(0.3, 1.0), (0.15, 0.5), (0.03, stepping.STRETCH[0]), (0.45, 1.5), (2.0, stepping.STRETCH[1]),
     (None, None)],
)  # fmt: skip
def test_a_step_is_stretched_to_the_length_asked_within_bounds(
    length_m: float | None, stretch: float | None
) -> None:
    got = stepping.stretch_for(_step(None), length_m)
    assert got == (None if stretch is None else pytest.approx(stretch, abs=1e-6))


@pytest.mark.parametrize(("head_z", "grows"), [(2.0, True), (0.9, False)])
def test_a_running_step_is_restretched_towards_the_middle_by_at_most_the_change(
    head_z: float, grows: bool
) -> None:
    p = _step(1.0)
    got = stepping.restretched(p, np.array([0.0, 1.6, head_z]), 0.8, 0.02, (1.0, 1.0))
    assert got == pytest.approx(1.02 if grows else 0.98)
    held = stepping.restretched(p, np.array([0.0, 1.6, head_z]), 0.8, 0.02, (0.0, 0.0))
    assert held == 1.0  # no room either way: the stretch holds


def test_no_lengthening_away_from_a_straight_planted_leg_behind() -> None:
    legs_m = np.zeros((2, 4, 3))
    legs_m[0, 3] = [0.0, 0.0, -0.4]  # the left ball behind its hip, the step going +Z
    legs_m[1, 3] = [0.0, 0.0, 0.4]  # the right ahead
    travel = np.array([0.0, 0.0, 0.3])
    straight = np.array([0.97, 0.5])
    assert stepping.room(np.array([1, 1]), straight, legs_m, travel) == (1.0, 0.0)
    assert stepping.room(np.array([1, 1]), straight[::-1], legs_m, travel) == (0.0, 1.0)
    assert stepping.room(np.array([0, 1]), straight, legs_m, travel) == (1.0, 1.0)  # lifted


def test_a_step_chains_only_late_with_both_feet_down() -> None:
    both, one = np.array([True, True]), np.array([True, False])
    assert stepping.chains(_step(1.0, 0.8), 0.0, both)
    assert not stepping.chains(_step(1.0, 0.5), 0.0, both)
    assert not stepping.chains(_step(1.0, 0.8), 0.0, one)


def test_the_stance_offset_puts_the_root_over_the_guards_feet() -> None:
    off = stepping.stance_offset(GUARD)
    assert abs(off[0]) < 0.05 and abs(off[2]) < 0.2  # over the feet, within the stance
    assert 0.7 < off[1] < 1.1  # the hips' height above the balls of the feet
