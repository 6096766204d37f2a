"""Issue 11's bounds: which figures a strike misses, named with the value and the bound."""

from __future__ import annotations

import pytest

from sparring.server.quality import targets


@pytest.mark.parametrize(("figure", "good", "bad"), [
    ("pelvis_ratio", 0.70, 0.69), ("lowest_joint_m", -0.01, -0.011),
    ("lowest_heel_m", 0.0, -0.02), ("support_skating_m", 0.01, 0.0101),
    ("worst_skating_m", 0.02, 0.03), ("peak_joint_speed_m_s", 15.0, 15.1),
    ("root_speed_m_s", 4.0, 4.2), ("bone_change_m", 1e-6, 1e-5), ("flips", 0.0, 1.0),
    ("hit_m", 0.01, float("inf")),
])  # fmt: skip
def test_each_bound_is_kept_at_its_value_and_broken_past_it(
    figure: str, good: float, bad: float
) -> None:
    assert targets.met(figure, good) and not targets.met(figure, bad)
    assert targets.misses({figure: good}) == []
    (said,) = targets.misses({figure: bad})
    assert said.startswith(f"{figure} ") and ("(>=" in said or "(<=" in said)


def test_misses_lists_only_the_figures_given_in_bound_order() -> None:
    got = targets.misses({"flips": 5.0, "pelvis_ratio": 0.5, "unknown": 1e9})
    assert got == ["pelvis_ratio 0.5 (>= 0.7)", "flips 5 (<= 0)"]
