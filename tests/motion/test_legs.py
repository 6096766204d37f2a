"""Both legs on given feet (two-bone IK per leg), and toes kept out of the floor."""

from __future__ import annotations

import numpy as np

from sparring.server.motion import characters, kinematics, legs, quat

SKEL = characters.library()["master"].skeleton
ROOT = np.array([0.0, 0.95, 0.0])


def _bent_pose() -> np.ndarray:
    lrot = quat.identity((SKEL.n_joints,))
    for side in legs.SIDES:  # knees bent forward a little, as in a guard
        lrot[SKEL.index(side + "UpLeg")] = quat.from_axis_angle(np.array([1.0, 0, 0]), -0.3)
        lrot[SKEL.index(side + "Leg")] = quat.from_axis_angle(np.array([1.0, 0, 0]), 0.6)
    return lrot


def _fk(lrot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lpos = SKEL.offsets_m.copy()
    lpos[0] = ROOT
    return kinematics.forward(SKEL, lrot, lpos)


def test_weight_one_puts_each_ankle_and_foot_on_its_target() -> None:
    lrot = _bent_pose()
    grot, gpos = _fk(lrot)
    j = legs.leg_joints(SKEL)
    target = gpos[j[:, 2]] + np.array([[0.03, 0.02, 0.05], [-0.02, 0.01, -0.04]])
    turn = quat.mul(quat.yaw_rotation(np.array([0.2, -0.1])), grot[j[:, 2]])
    out = legs.place(SKEL, ROOT, lrot, target, turn, np.ones(2))
    grot2, gpos2 = _fk(out)
    np.testing.assert_allclose(gpos2[j[:, 2]], target, atol=1e-9)
    assert np.all(quat.angle(quat.mul(quat.inv(grot2[j[:, 2]]), turn)) < 1e-6)
    untouched = np.setdiff1d(np.arange(SKEL.n_joints), j[:, :3].ravel())
    np.testing.assert_array_equal(out[untouched], lrot[untouched])


def test_weight_zero_leaves_the_pose_and_knees_keep_their_side() -> None:
    lrot = _bent_pose()
    j = legs.leg_joints(SKEL)
    _, gpos = _fk(lrot)
    same = legs.place(SKEL, ROOT, lrot, gpos[j[:, 2]] + 0.1, quat.identity((2,)), np.zeros(2))
    np.testing.assert_array_equal(same, lrot)
    higher = gpos[j[:, 2]] + np.array([0.0, 0.08, 0.0])  # feet lifted: knees bend more
    _, gpos2 = _fk(legs.place(SKEL, ROOT, lrot, higher, _fk(lrot)[0][j[:, 2]], np.ones(2)))
    assert np.all(gpos2[j[:, 1], 2] > gpos[j[:, 1], 2])  # still forward, further


def test_a_toe_under_the_floor_is_bent_up_to_it() -> None:
    lrot = _bent_pose()
    tip = SKEL.index("LeftToeTip")
    low = np.array([0.0, 0.95 - _fk(lrot)[1][tip, 1] - 0.02, 0.0])  # tip 2 cm under
    out = legs.clear_toes(SKEL, low, lrot)
    lpos = SKEL.offsets_m.copy()
    lpos[0] = low
    gpos = kinematics.forward(SKEL, out, lpos)[1]
    assert -1e-3 < gpos[tip, 1] < 2e-3
    np.testing.assert_array_equal(np.delete(out, legs.leg_joints(SKEL)[:, 3], 0),
                                  np.delete(lrot, legs.leg_joints(SKEL)[:, 3], 0))  # fmt: skip


def test_refreshing_the_legs_equals_a_whole_forward_pass() -> None:
    lrot = _bent_pose()
    fk = legs.forward(SKEL, ROOT, lrot)
    moved = lrot.copy()
    for side in legs.SIDES:
        moved[SKEL.index(side + "Foot")] = quat.from_axis_angle(np.array([1.0, 0, 0]), 0.4)
        moved[SKEL.index(side + "UpLeg")] = quat.from_axis_angle(np.array([0.0, 0, 1]), 0.2)
    grot, gpos = legs.refresh_legs(SKEL, fk, moved)
    want_rot, want_pos = legs.forward(SKEL, ROOT, moved)
    np.testing.assert_allclose(gpos, want_pos, atol=1e-12)
    np.testing.assert_allclose(grot, want_rot, atol=1e-12)
