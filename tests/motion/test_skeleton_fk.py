from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sparring.server.motion import kinematics, quat
from sparring.server.motion.skeleton import Skeleton


def chain(n: int) -> Skeleton:
    return Skeleton(
        tuple(f"j{i}" for i in range(n)), np.arange(-1, n - 1), np.tile([0.0, 0.1, 0.0], (n, 1))
    )


def test_shape_checks_name_the_problem() -> None:
    with pytest.raises(ValueError, match="parents first"):
        Skeleton(("a", "b", "c"), np.array([-1, 2, 0]), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="unique"):
        Skeleton(("a", "a"), np.array([-1, 0]), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="only root"):
        Skeleton(("a", "b"), np.array([-1, -1]), np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"\(2, 3\)"):
        Skeleton(("a", "b"), np.array([-1, 0]), np.zeros((3, 3)))


def test_levels_and_chain() -> None:
    s = Skeleton(("r", "a", "b", "c"), np.array([-1, 0, 0, 1]), np.zeros((4, 3)))
    assert [lv.tolist() for lv in s.levels] == [[0], [1, 2], [3]]
    assert s.chain("r", "c") == [0, 1, 3]
    with pytest.raises(ValueError):
        s.chain("b", "c")
    with pytest.raises(KeyError, match="'zz'"):
        s.index("zz")


def test_fk_hand_checked_chain() -> None:
    s = chain(3)
    lrot = quat.identity((3,))
    lrot[1] = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), np.pi / 2)
    _, gpos = kinematics.forward(s, lrot, s.offsets_m)
    # Joint 1 turns the rest of the chain to point along -X.
    np.testing.assert_allclose(gpos, [[0, 0.1, 0], [0, 0.2, 0], [-0.1, 0.2, 0]], atol=1e-12)


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 6), st.integers(1, 4), st.integers(0, 2**31 - 1))
def test_fk_batched_equals_single(n_joints: int, n_frames: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    parents = np.array([-1] + [int(rng.integers(0, j)) for j in range(1, n_joints)])
    s = Skeleton(
        tuple(f"j{i}" for i in range(n_joints)), parents, rng.standard_normal((n_joints, 3))
    )
    lrot = quat.normalize(rng.standard_normal((n_frames, n_joints, 4)))
    lpos = rng.standard_normal((n_frames, n_joints, 3))
    grot, gpos = kinematics.forward(s, lrot, lpos)
    for f in range(n_frames):
        g1, p1 = kinematics.forward(s, lrot[f], lpos[f])
        np.testing.assert_allclose(gpos[f], p1, atol=1e-12)
        np.testing.assert_allclose(grot[f], g1, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(grot, axis=-1), 1.0, atol=1e-12)
    # to_local inverts the sweep.
    back = kinematics.to_local(s, grot)
    np.testing.assert_allclose(np.abs(np.sum(back * lrot, axis=-1)), 1.0, atol=1e-9)
