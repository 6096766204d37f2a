"""The matrix kernels of the hot path, and figure 10's closed-form step."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sparring.server.adapt import solve, vec
from sparring.server.motion import quat

unit_quats = st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(
    lambda q: float(np.linalg.norm(q)) > 0.1
).map(lambda q: np.asarray(q) / np.linalg.norm(q))
points = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).map(np.asarray)


@given(unit_quats, points)
def test_matrices_rotate_like_their_quaternions_and_convert_back(q: np.ndarray,
                                                                  v: np.ndarray) -> None:
    m = vec.mat_of_quat(q)
    assert np.allclose(vec.apply(m, v), quat.apply(q, v), atol=1e-12)
    assert np.allclose(m @ m.T, np.eye(3), atol=1e-12)
    assert abs(abs(float(np.dot(vec.quat_of_mat(m), q))) - 1.0) < 1e-12


def test_shortest_arc_matrix_takes_u_onto_v() -> None:
    u = vec.unit(np.array([[1.0, 0.2, -0.3], [0.0, 1.0, 0.0]]))
    v = np.array([[0.1, 2.0, 0.4], [0.0, 1.0, 1e-9]])
    assert np.allclose(vec.apply(vec.mat_between(u, v), u), vec.unit(v), atol=1e-12)


@settings(max_examples=200)
@given(points, points, st.floats(0.05, 1.0))
def test_a_swing_is_the_smallest_turn_into_reach(v: np.ndarray, t: np.ndarray,
                                                 radius: float) -> None:
    m, theta = solve._swing(v, t, np.asarray(radius), np.pi, np.asarray(True))
    gap = float(np.linalg.norm(m @ v - t))
    ang = np.arccos(np.clip(np.dot(vec.unit(v), vec.unit(t)), -1.0, 1.0))
    before = float(np.linalg.norm(v - t))
    if before <= radius:
        assert theta < 1e-12  # already within reach: nothing turns (rounding at the rim)
    elif np.linalg.norm(v) < 1e-6 or ang < 1e-6 or ang > np.pi - 1e-6:
        assert gap <= before + 1e-9  # (near) parallel: an ill-defined plane, never worse
    else:
        # within reach if any turn can get there, else as close as turning gets
        best = abs(float(np.linalg.norm(v)) - float(np.linalg.norm(t)))
        assert gap <= max(radius, best) + 1e-9
        # and no smaller turn would do: a little less leaves it out of reach
        less, _ = solve._swing(v, t, np.asarray(radius), 0.999 * float(theta),
                               np.asarray(True))
        if theta > 1e-6:
            assert np.linalg.norm(less @ v - t) > min(gap, radius) - 1e-12


def test_a_swing_never_passes_its_limit() -> None:
    _, theta = solve._swing(np.array([1.0, 0, 0]), np.array([0.0, 3.0, 0]), np.asarray(0.1),
                            0.2, np.asarray(True))
    assert theta == 0.2
