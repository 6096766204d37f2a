"""Two-bone IK: reached targets, clamped unreachable ones, preserved lengths, hinge rotations."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from sparring.server.motion import ik, quat

coords = st.floats(-2.0, 2.0, allow_nan=False)
vec3 = hnp.arrays(np.float64, (3,), elements=coords)
length = st.floats(0.05, 1.0)


@settings(max_examples=300, deadline=None)
@given(vec3, vec3, length, length, vec3)
def test_reachable_targets_are_reached_exactly(root, direction, l1, l2, pole):
    n = np.linalg.norm(direction)
    if n < 1e-6:
        return
    lo, hi = abs(l1 - l2) + 1e-3 * (l1 + l2), (l1 + l2) * (1 - 1e-3)
    if hi - lo < 1e-6:
        return
    dist = lo + (hi - lo) * (0.5 + 0.5 * np.sin(n))  # any distance inside the reach
    target = root + direction / n * dist
    sol = ik.solve(root, target, l1, l2, pole)
    assert np.linalg.norm(sol.end_m - target) < 1e-9
    assert sol.residual_m < 1e-9
    assert abs(np.linalg.norm(sol.mid_m - root) - l1) < 1e-9
    assert abs(np.linalg.norm(sol.end_m - sol.mid_m) - l2) < 1e-9


@settings(max_examples=300, deadline=None)
@given(vec3, vec3, length, length, vec3)
def test_any_target_clamps_without_nan_and_keeps_lengths(root, target, l1, l2, pole):
    sol = ik.solve(root, target, l1, l2, pole)
    for a in (sol.mid_m, sol.end_m, sol.residual_m):
        assert np.all(np.isfinite(a))
    assert abs(np.linalg.norm(sol.mid_m - root) - l1) < 1e-9
    assert abs(np.linalg.norm(sol.end_m - sol.mid_m) - l2) < 1e-9
    # Never straight: the end stays short of full extension.
    assert np.linalg.norm(sol.end_m - root) <= (l1 + l2) * (1 - 1e-3) + 1e-12


def test_a_pole_almost_along_the_chain_keeps_the_bone_lengths():
    # Found by hypothesis: the pole's remainder across the axis was mostly rounding, so
    # the bend had a component along the axis and the upper bone came out 1.6e-7 long.
    root, pole = np.array([0.0, 1.0, 1.0]), np.array([0.0, 1.0, 1.0])
    sol = ik.solve(root, [1e-9, 0.0, 0.0], 1.0, 1.0, pole)
    assert abs(np.linalg.norm(sol.mid_m - root) - 1.0) < 1e-12
    assert abs(np.linalg.norm(sol.end_m - sol.mid_m) - 1.0) < 1e-12


def test_unreachable_target_stops_on_the_ray_short_of_straight():
    sol = ik.solve([0.0, 0.0, 0.0], [0.0, -3.0, 0.0], 0.5, 0.5, [0.0, 0.0, 1.0])
    np.testing.assert_allclose(sol.end_m, [0.0, -0.999, 0.0], atol=1e-12)
    np.testing.assert_allclose(sol.residual_m, 2.001, atol=1e-12)
    assert sol.mid_m[2] > 0.0  # bulges towards the pole (the knee forward)


def test_hand_checked_right_angle_knee():
    # 3-4-5 triangle: hip at origin, ankle 0.5 m below, thigh 0.3, shin 0.4.
    sol = ik.solve([0.0, 0.0, 0.0], [0.0, -0.5, 0.0], 0.3, 0.4, [0.0, 0.0, 1.0])
    np.testing.assert_allclose(sol.mid_m, [0.0, -0.18, 0.24], atol=1e-12)


def test_vectorised_over_leading_axes():
    rng = np.random.default_rng(1)
    root, target, pole = rng.normal(size=(3, 4, 5, 3))
    sol = ik.solve(root, target, 0.4, 0.45, pole)
    assert sol.mid_m.shape == (4, 5, 3) and sol.residual_m.shape == (4, 5)
    one = ik.solve(root[2, 3], target[2, 3], 0.4, 0.45, pole[2, 3])
    np.testing.assert_allclose(sol.mid_m[2, 3], one.mid_m, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(vec3, vec3, hnp.arrays(np.float64, (4,), elements=st.floats(-1, 1)))
def test_bone_rotations_reproduce_the_solved_chain(target, pole, parent):
    if np.linalg.norm(parent) < 0.1:
        return
    parent = quat.normalize(parent)
    root = np.array([0.1, 0.9, 0.0])
    up_off, lo_off = np.array([0.0, -0.43, 0.0]), np.array([0.0, -0.42, 0.0])
    sol = ik.solve(root, target, 0.43, 0.42, pole)
    ql1, ql2 = ik.bone_rotations(
        parent, up_off, lo_off, [0.0, 0.0, 1.0], root, sol.mid_m, sol.end_m
    )
    g1 = quat.mul(parent, ql1)
    mid = root + quat.apply(g1, up_off)
    end = mid + quat.apply(quat.mul(g1, ql2), lo_off)
    np.testing.assert_allclose(mid, sol.mid_m, atol=1e-9)
    np.testing.assert_allclose(end, sol.end_m, atol=1e-9)
    # The lower bone is a pure hinge about the local X axis (the knee's axis for pole +Z).
    assert abs(ql2[1]) < 1e-7 and abs(ql2[2]) < 1e-7
    # The rest pole (+Z) ends up on the bulge side of the chain.
    assert np.dot(quat.apply(g1, [0.0, 0.0, 1.0]), sol.mid_m - 0.5 * (root + sol.end_m)) > -1e-9


def test_chain_lengths():
    l1, l2 = ik.chain_lengths([0, 0, 0], [0, 3, 4], [0, 3, 6])
    assert (l1, l2) == (5.0, 2.0)
