"""The compiled legs (``motion.pose_kernels``) against their reference (``motion.legs``).

Every built-in character, random poses bent up to about 35 degrees per joint, feet put on
random spots near where they are (some out of reach), weights 0, partial and 1: the two
agree to 1e-12 (quaternions compared up to sign), so the tests of ``legs`` and of the
footing hold for the fast path the tick uses.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from sparring.server.motion import characters, legs, pose_kernels, quat
from sparring.server.motion.sampling import Pose
from sparring.server.motion.skeleton import Skeleton

NAMES = sorted(characters.library())


def _poses(
    name: str, seed: int, n: int
) -> Iterator[tuple[Skeleton, pose_kernels.LegIndex, Pose, legs.FK]]:
    """``n`` random poses of a character (every joint bent up to about 35 degrees), each
    with the skeleton, its ``LegIndex`` and the reference forward kinematics."""
    skel = characters.library()[name].skeleton
    ix = pose_kernels.leg_index(skel)
    rng = np.random.default_rng(seed)
    bend = rng.normal(0, 0.3, (n, len(skel.names), 4)) * [1, 1, 1, 0]
    roots = np.array([0.0, 0.9, 0.0]) + rng.normal(0, 0.05, (n, 3))
    for root, b in zip(roots, bend, strict=True):
        lrot = quat.normalize(quat.identity((len(skel.names),)) + b)
        yield skel, ix, (root, lrot), legs.forward(skel, root, lrot)


def _same_rot(a: np.ndarray, b: np.ndarray) -> None:
    np.testing.assert_allclose(np.abs(np.sum(a * b, axis=-1)), 1.0, atol=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_forward_and_refresh_equal_the_reference(name: str) -> None:
    for skel, ix, (root, lrot), ref in _poses(name, 1, 20):
        grot, gpos = pose_kernels.forward(ix.parents, ix.offsets_m, root, lrot)
        np.testing.assert_allclose(gpos, ref[1], atol=1e-12)
        _same_rot(grot, ref[0])
        bent = lrot.copy()
        bent[ix.legs[:, 1]] = quat.normalize(bent[ix.legs[:, 1]] + [0.2, 0.0, 0.0, 0.0])
        got = pose_kernels.refresh_legs(
            ix.parents, ix.offsets_m, ix.legs, ix.tips, grot, gpos, bent
        )
        want = legs.refresh_legs(skel, ref, bent)
        np.testing.assert_allclose(got[1], want[1], atol=1e-12)
        _same_rot(got[0], want[0])


@pytest.mark.parametrize("name", NAMES)
def test_place_equals_the_reference(name: str) -> None:
    rng = np.random.default_rng(2)
    for k, (skel, ix, (root, lrot), fk) in enumerate(_poses(name, 12, 40)):
        ball_now, foot_now = legs.feet_now(fk, skel)
        reach = 0.6 if k % 5 == 0 else 0.15  # one in five out of reach
        ball = ball_now + rng.normal(0, reach, (2, 3))
        foot = quat.normalize(foot_now + rng.normal(0, 0.2, (2, 4)))
        weight = np.array([[1.0, 1.0], [0.0, 1.0], [0.3, 0.8], [1.0, 0.0]][k % 4])
        got = pose_kernels.place(ix.parents, ix.offsets_m, ix.legs, lrot, ball, foot, weight, *fk)
        want = legs.place(skel, root, lrot, legs.ankle_for_ball(skel, ball, foot), foot, weight, fk)
        _same_rot(got, want)


@pytest.mark.parametrize("name", NAMES)
def test_clear_toes_equals_the_reference(name: str) -> None:
    rng = np.random.default_rng(3)
    lifted = 0
    for skel, ix, (root, lrot), fk in _poses(name, 13, 30):
        floor = float(np.max(fk[1][ix.tips, 1])) + rng.uniform(-0.05, 0.05)  # some under it
        got = pose_kernels.clear_toes(ix.parents, ix.offsets_m, ix.legs, ix.tips, lrot, *fk, floor)
        want = legs.clear_toes(skel, root, lrot, floor, fk=fk)
        _same_rot(got, want)
        lifted += not np.array_equal(got, lrot)
    assert lifted >= 10  # the lift itself was compared, not only poses left alone


def test_slerp_rows_equals_quat_slerp_including_near_and_opposite_rows() -> None:
    rng = np.random.default_rng(4)
    a = quat.normalize(rng.normal(size=(24, 4)))
    b = quat.normalize(rng.normal(size=(24, 4)))
    b[:4] = a[:4]  # identical rows: the linear branch
    b[4:8] = -quat.normalize(a[4:8] + 1e-7)  # nearly the same rotation, other hemisphere
    for t in (0.0, 0.25, 0.5, 0.9, 1.0):
        got = pose_kernels.slerp_rows(a, b, t)
        np.testing.assert_allclose(got, quat.slerp(a, b, np.full(24, t)), atol=1e-12)
