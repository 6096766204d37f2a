"""Autonomous mode's rules: tempo, openings, combinations, and aggression by level."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from sparring.server.behaviour.autonomy import AGGRESSION, GUARD_DROP_M, Autonomy, opening

HEAD = np.array([0.0, 1.6, 1.0])
UP = HEAD + np.array([0.15, -0.1, -0.25])
DOWN = HEAD + np.array([0.2, -GUARD_DROP_M - 0.05, 0.0])


def test_an_opening_is_a_hand_down_and_the_side_it_leaves() -> None:
    assert opening(HEAD, {"hand_left": UP, "hand_right": UP}) is None
    assert opening(HEAD, {"hand_left": DOWN, "hand_right": UP}) == "right"
    assert opening(HEAD, {"hand_left": UP, "hand_right": DOWN}) == "left"
    assert opening(HEAD, {}) is None and opening(None, {"hand_left": DOWN}) is None


def run(level: int, open_side: str | None, seconds: float, seed: int = 0) -> list:
    a = Autonomy(level, seed)
    out = []
    for k in range(int(seconds * 60)):
        t = k / 60
        made = a.decide(0, t, open_side)
        if made is not None:
            out.append((t, *made))
    return out


def test_no_attack_before_the_first_wait_then_at_the_opening_at_once() -> None:
    attacks = run(3, "left", 30.0)
    first = attacks[0][0]
    assert AGGRESSION[3].interval_s <= first <= 1.5 * AGGRESSION[3].interval_s + 1 / 60
    assert all(order.endswith("-left") for _, order, why in attacks if why == "opening")


def test_with_no_opening_it_waits_its_patience_then_attacks_anyway() -> None:
    attacks = run(3, None, 30.0)
    gaps = np.diff([t for t, _, why in attacks if why == "tempo"])
    lo = AGGRESSION[3].interval_s + AGGRESSION[3].patience_s
    assert attacks and all(why in ("tempo", "combination") for _, _, why in attacks)
    assert gaps.min() >= lo - 1 / 60


def test_a_combination_follows_with_the_other_hand() -> None:
    attacks = run(5, "right", 60.0)
    combos = [i for i, (_, _, why) in enumerate(attacks) if why == "combination"]
    assert combos
    for i in combos:
        assert attacks[i][1].split("-")[1] != attacks[i - 1][1].split("-")[1]


def test_the_same_seed_decides_the_same() -> None:
    assert run(4, None, 30.0, seed=7) == run(4, None, 30.0, seed=7)
    assert run(4, None, 30.0, seed=7) != run(4, None, 30.0, seed=8)


@pytest.mark.parametrize("open_side", ["left", None])
def test_aggression_rises_with_the_level_in_steps(open_side: str | None) -> None:
    per_minute = [len(run(level, open_side, 120.0)) / 2.0 for level in range(1, 6)]
    assert all(b > a for a, b in itertools.pairwise(per_minute)), per_minute
    assert per_minute[-1] >= 2.5 * per_minute[0], per_minute
