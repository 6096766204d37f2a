"""The fade from the last pose shown into a new clip (``behaviour.fading``)."""

from __future__ import annotations

import numpy as np
import pytest

from sparring.server.behaviour import fading
from sparring.server.behaviour.layering import upper_body
from sparring.server.motion import characters, kinematics, quat

SKEL = characters.library()["master"].skeleton
UPPER = upper_body(SKEL)


def _poses(arm_rad: float) -> tuple[tuple, tuple]:
    """The rest pose 1 m up, and the same with the left arm turned ``arm_rad`` and the
    root 10 cm aside."""
    base = (np.array([0.0, 1.0, 0.0]), quat.identity((SKEL.n_joints,)))
    lrot = base[1].copy()
    lrot[SKEL.index("LeftArm")] = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), arm_rad)
    return (base[0] + [0.1, 0.0, 0.0], lrot), base


def test_the_fade_starts_at_the_pose_shown_and_ends_on_the_clip() -> None:
    start, base = _poses(1.4)
    f = fading.Fade(start, 0.0, 0.2, lengthen_arms=True)
    first, done = f.apply(base, 0.0, SKEL, UPPER)
    np.testing.assert_allclose(first[0], start[0], atol=1e-12)
    np.testing.assert_allclose(np.abs(np.sum(first[1] * start[1], axis=-1)), 1.0, atol=1e-9)
    assert not done
    last, done = f.apply(base, f.arms_s, SKEL, UPPER)
    np.testing.assert_allclose(last[0], base[0], atol=1e-12)
    np.testing.assert_allclose(np.abs(np.sum(last[1] * base[1], axis=-1)), 1.0, atol=1e-9)
    assert done


def test_arms_far_from_the_clip_fade_slower_than_the_legs_and_root() -> None:
    start, base = _poses(1.4)  # the hand ~0.6 m from the clip's
    f = fading.Fade(start, 0.0, 0.2, lengthen_arms=True)
    f.apply(base, 0.0, SKEL, UPPER)
    a = kinematics.pose_positions(SKEL, *start)[UPPER]
    b = kinematics.pose_positions(SKEL, *base)[UPPER]
    gap = np.linalg.norm((a - a[0]) - (b - b[0]), axis=-1).max()
    assert f.arms_s == pytest.approx(min(gap / fading.ARMS_M_S, fading.MAX_ARMS_S))
    assert f.arms_s > 0.3
    at_legs_end, done = f.apply(base, 0.2, SKEL, UPPER)  # the legs' and root's fade is over
    np.testing.assert_allclose(at_legs_end[0], base[0], atol=1e-12)
    assert not done
    arm = SKEL.index("LeftArm")
    assert abs(np.sum(at_legs_end[1][arm] * base[1][arm])) < 1.0 - 1e-4  # the arm still on its way


def test_a_small_gap_or_a_fade_without_lengthening_keeps_its_length() -> None:
    start, base = _poses(0.05)
    f = fading.Fade(start, 0.0, 0.2, lengthen_arms=True)
    f.apply(base, 0.0, SKEL, UPPER)
    assert f.arms_s == 0.2
    start, base = _poses(1.4)
    g = fading.Fade(start, 0.0, 0.2)
    g.apply(base, 0.0, SKEL, UPPER)
    assert g.arms_s == 0.2 and g.apply(base, 0.2, SKEL, UPPER)[1]


def test_a_fade_given_its_base_takes_its_lengths_on_the_first_tick() -> None:
    """A captured defence fades from the guard shown with its own first pose as base."""
    start, base = _poses(1.4)
    f = fading.Fade(start, 0.0, 0.05, base)
    pose, done = f.apply(base, 0.0, SKEL, UPPER)
    assert f.arms_s == 0.05 and not done
    np.testing.assert_allclose(pose[0], start[0], atol=1e-12)
    assert f.apply(base, 0.05, SKEL, UPPER)[1]
