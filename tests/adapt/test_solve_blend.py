"""Constraint solving, blending and contact synchronisation on small cases."""

from __future__ import annotations

import numpy as np
import pytest

from sparring.server.adapt import blend, feet, solve
from sparring.server.adapt import body as bd
from sparring.server.adapt import decode as dc
from sparring.server.adapt import representation as rp
from sparring.server.motion import characters, kinematics, quat
from tests.adapt import synthetic

CHARS = characters.library()


def _stance(name: str) -> tuple[dc.Posed, bd.Body]:
    skel = CHARS["master"].skeleton
    grot, gpos = kinematics.forward(skel, *synthetic.stance(skel, 1))
    body = bd.body_of(CHARS[name].skeleton)
    return dc.decode(rp.encode(gpos, grot, bd.body_of(skel)), body), body


@pytest.mark.parametrize("order", solve.ORDERS)
def test_a_near_target_needs_the_limb_only_and_keeps_the_rest(order: str) -> None:
    posed, body = _stance("kid")
    c = solve.chain(order)
    target = posed.gpos_m[0, c.effector] + [0.0, 0.03, 0.05]
    s = solve.solve(posed, body, order, target)
    assert s.parts[0] == 1 and s.residual_m[0] < 1e-6
    still = np.setdiff1d(np.arange(bd.J), np.r_[bd.LIMB_MID[c.limb], c.distal])
    assert np.allclose(s.posed.gpos_m[0, still], posed.gpos_m[0, still], atol=1e-12)


@pytest.mark.parametrize("order", solve.ORDERS)
def test_a_far_target_uses_three_parts_and_never_moves_the_support_foot(order: str) -> None:
    posed, body = _stance("giant")
    c = solve.chain(order)
    target = posed.gpos_m[0, c.effector] + [0.0, 0.5, 1.0]
    s = solve.solve(posed, body, order, target)
    assert s.parts[0] == 3
    support = [0, 1] if c.limb < 2 else [3 - c.limb]
    feet_idx = np.r_[bd.FEET[support], bd.TOE_BASES[support], bd.TOE_TIPS[support]]
    assert np.allclose(s.posed.gpos_m[0, feet_idx], posed.gpos_m[0, feet_idx], atol=1e-12)
    assert s.residual_m[0] < np.linalg.norm(target - posed.gpos_m[0, c.effector])


def test_solved_poses_stay_consistent_with_forward_kinematics() -> None:
    posed, body = _stance("lanky")
    s = solve.solve(posed, body, "kick-left", posed.gpos_m[0, 20] + [0.1, 0.5, 0.6])
    lrot, lpos = dc.local(s.posed, body)
    _, fk = kinematics.forward(CHARS["lanky"].skeleton, lrot, lpos)
    assert np.abs(fk - s.posed.gpos_m).max() < 1e-9


def test_displacement_ramps_smoothly_to_one_at_contact_and_back() -> None:
    w = solve.displacement_weights(30, 5, 15, 25)
    assert w[:6].max() == 0.0 and w[15] == 1.0 and w[25:].max() == 0.0
    assert np.all(np.diff(w[5:16]) >= 0) and np.all(np.diff(w[15:26]) <= 0)
    assert abs(w[6] - w[5]) < 0.01  # no jerk at the start


def test_unknown_orders_are_refused() -> None:
    with pytest.raises(ValueError, match="unknown order"):
        solve.chain("headbutt")


def test_sync_waits_for_the_support_foot_and_skips_to_a_planted_strike_frame() -> None:
    cur = np.ones((20, 2), bool)
    cur[:7, 1] = False  # right foot in the air until frame 7
    strike = np.ones((30, 2), bool)
    strike[:4, 1] = False
    assert blend.sync(cur, 2, strike, support=1) == (5, 4)
    assert blend.sync(cur, 2, strike, support=0) == (0, 0)
    assert blend.sync(np.zeros((5, 2), bool), 0, strike, support=0) == (-1, -1)


def test_inertialisation_starts_where_the_old_motion_was_and_ends_on_the_new() -> None:
    rng = np.random.default_rng(2)
    old = quat.normalize(rng.normal(size=(2, 5, 4)))
    new = quat.normalize(rng.normal(size=(12, 5, 4)))
    root_old, root_new = np.zeros((2, 3)), np.ones((12, 3))
    rot, root = blend.inertialize(old, root_old, new, root_new, 1 / 30, blend_s=0.2)
    assert np.allclose(np.abs(np.sum(rot[0] * old[1], axis=-1)), 1.0, atol=1e-9)
    assert np.allclose(root[0], root_old[1])
    assert np.allclose(np.abs(np.sum(rot[6:] * new[6:], axis=-1)), 1.0, atol=1e-9)
    assert np.allclose(root[6:], root_new[6:])


def test_crossfade_weights_pick_each_motion_at_the_ends() -> None:
    a, b = quat.identity((3, 4)), quat.from_euler("ZXY", np.full((3, 4, 3), 0.4))
    w = blend.ramp(3, 2)
    rot, _ = blend.crossfade(a, np.zeros((3, 3)), b, np.ones((3, 3)), w)
    assert np.allclose(rot[0], a[0]) and np.allclose(np.abs(np.sum(rot[2] * b[2], -1)), 1.0)


def test_contacts_are_detected_held_and_released_smoothly() -> None:
    planted = np.zeros((20, 2), bool)
    planted[5:12, 0] = True
    w, anchor = feet.weights_and_anchors(planted, ramp=3)
    assert np.all(w[5:12, 0] == 1.0) and np.all(anchor[5:12, 0] == 5)
    assert 0.0 < w[13, 0] < 1.0 and w[16, 0] == 0.0 and 0.0 < w[3, 0] < 1.0
    gaps = np.ones((10, 2), bool)
    gaps[4:6] = False
    assert feet.fill_gaps(gaps).all()
