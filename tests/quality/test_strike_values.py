"""A strike's figures (``quality.strike``) on the hand-checkable leg: held skating, the hit."""

from __future__ import annotations

import numpy as np
import pytest

from sparring.server.motion import bvh
from sparring.server.quality import contacts
from sparring.server.quality import strike as qs
from tests.quality.test_quality_figures import ROLES, leg_bvh

#: The leg's root slides 1 cm a frame along +X over 8 frames.
SLIDE = np.array([[0.01 * k, 1.0, 0.0] for k in range(8)])
TOE_AT_0 = np.array([0.0, 0.025, 0.1])  # the ball of the foot at frame 0 (rest offsets)


def _facts(held: list[int], target: np.ndarray = TOE_AT_0, reachable: bool = True) -> qs.Facts:
    flags = np.zeros(len(SLIDE), bool)
    flags[held] = True
    return qs.Facts(0, flags, 3, 0, target, reachable)


def test_the_support_foot_skates_by_its_travel_while_held_only() -> None:
    m = bvh.parse(leg_bvh(SLIDE))
    values, q = qs.values(m, ROLES, _facts([2, 3, 4, 5]))
    assert values["support_skating_m"] == pytest.approx(0.03, abs=1e-6)  # 3 steps of 1 cm
    assert qs.values(m, ROLES, _facts([2, 3, 6, 7]))[0]["support_skating_m"] == pytest.approx(
        0.01, abs=1e-6)  # two holds of one step each: the longest run counts  # fmt: skip
    assert qs.values(m, ROLES, _facts([]))[0]["support_skating_m"] == 0.0
    assert values["lowest_joint_m"] == pytest.approx(q.lowest_joint_m)  # the motion's own


def test_the_hit_is_the_strike_point_to_the_target_at_contact() -> None:
    m = bvh.parse(leg_bvh(SLIDE))
    near = qs.values(m, ROLES, _facts([], TOE_AT_0 + np.array([0.0, 0.0, 0.02])))[0]
    assert near["hit_m"] == pytest.approx(0.02, abs=1e-6)
    assert qs.misses(near, reachable=True) == ["hit_m 0.02 (<= 0.01)"]


def test_an_unreachable_target_is_not_judged_on_its_hit() -> None:
    m = bvh.parse(leg_bvh(SLIDE))
    far = qs.values(m, ROLES, _facts([], TOE_AT_0 + np.array([0.0, 0.0, 2.0]), reachable=False))[0]
    assert far["hit_m"] == float("inf")
    assert "hit_m" not in " ".join(qs.misses(far, reachable=False))
    assert any(s.startswith("hit_m inf") for s in qs.misses(far, reachable=True))


def test_held_skating_counts_the_stiller_point_of_the_foot() -> None:
    """A pivot on the ball (the heel swings 2 cm a frame, the ball stays) is no slide."""
    n = 5
    ball = np.zeros((n, 3))
    heel = np.stack([[0.02 * k, 0.08, -0.15] for k in range(n)])
    held = np.ones(n, bool)
    assert contacts.held_skating_m(np.stack((heel, ball), axis=1), held) == 0.0
    assert contacts.held_skating_m(np.stack((heel, heel), axis=1), held) == pytest.approx(0.08)


@pytest.mark.parametrize(("held", "target", "match"), [
    (np.zeros((8, 2), bool), TOE_AT_0, "held must be"),
    (np.zeros(8, bool), np.zeros(2), "target_m must be"),
])  # fmt: skip
def test_facts_of_the_wrong_shape_are_one_clear_error(
    held: np.ndarray, target: np.ndarray, match: str
) -> None:
    with pytest.raises(ValueError, match=match):
        qs.Facts(0, held, 3, 0, target, True)


def test_facts_for_another_motion_are_one_clear_error() -> None:
    m = bvh.parse(leg_bvh(SLIDE[:5]))
    with pytest.raises(ValueError, match="the motion has 5"):
        qs.values(m, ROLES, _facts([1]))
