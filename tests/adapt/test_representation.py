"""Encode/decode round trips and retargeting invariants of the representation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sparring.server.adapt import body as bd
from sparring.server.adapt import decode as dc
from sparring.server.adapt import representation as rp
from sparring.server.adapt import spline
from sparring.server.motion import characters, kinematics
from tests.adapt import synthetic

CHARS = characters.library()
NAMES = sorted(CHARS)


def _encoded(name: str, seed: int = 0, n: int = 12) -> tuple[rp.Rep, np.ndarray]:
    skel = CHARS[name].skeleton
    lrot, lpos = synthetic.wobble(skel, n, seed)
    grot, gpos = kinematics.forward(skel, lrot, lpos)
    return rp.encode(gpos, grot, bd.body_of(skel)), gpos


@pytest.mark.parametrize("name", NAMES)
def test_round_trip_on_the_same_character_gives_the_same_joints(name: str) -> None:
    rep, gpos = _encoded(name, seed=NAMES.index(name))
    body = bd.body_of(CHARS[name].skeleton)
    posed = dc.decode(rep, body)
    assert np.abs(posed.gpos_m - gpos).max() < 1e-6
    lrot, lpos = dc.local(posed, body)
    _, again = kinematics.forward(CHARS[name].skeleton, lrot, lpos)
    assert np.abs(again - gpos).max() < 1e-6


def test_decoding_on_a_batch_of_characters_equals_one_at_a_time() -> None:
    rep, _ = _encoded("master")
    batch = bd.stack([CHARS[n].skeleton for n in NAMES])
    together = dc.decode(rep, batch.per_character())
    for i, name in enumerate(NAMES):
        alone = dc.decode(rep, bd.body_of(CHARS[name].skeleton))
        assert np.allclose(together.gpos_m[i], alone.gpos_m, atol=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_decoding_on_another_character_gives_its_bone_lengths(name: str) -> None:
    rep, _ = _encoded("master", seed=3)
    skel = CHARS[name].skeleton
    body = bd.body_of(skel)
    posed = dc.decode(rep, body)
    par = skel.parents[1:]
    bones = np.linalg.norm(posed.gpos_m[:, 1:] - posed.gpos_m[:, par], axis=-1)
    assert np.allclose(bones, body.bone_m[1:], atol=1e-9)
    lrot, lpos = dc.local(posed, body)
    _, fk = kinematics.forward(skel, lrot, lpos)
    assert np.abs(fk - posed.gpos_m).max() < 1e-9


@pytest.mark.parametrize("name", NAMES)
def test_limbs_keep_their_direction_and_swivel_on_another_character(name: str) -> None:
    rep, _ = _encoded("lanky", seed=5)
    body = bd.body_of(CHARS[name].skeleton)
    again = rp.encode(*_pos_rot(dc.decode(rep, body)), body)
    assert np.allclose(again.limb_l, rep.limb_l, atol=1e-9)
    assert np.allclose(np.cos(again.limb_alpha - rep.limb_alpha), 1.0, atol=1e-9)


def _pos_rot(p: dc.Posed) -> tuple[np.ndarray, np.ndarray]:
    return p.gpos_m, p.grot


def test_a_straight_limb_is_not_hyperextended() -> None:
    rep, _ = _encoded("master")
    stretched = rp.Rep(
        rep.root_n, rep.rot, rep.spine_n, rep.spine_u, rep.limb_l * 3.0, rep.limb_alpha
    )
    posed = dc.decode(stretched, bd.body_of(CHARS["giant"].skeleton))
    p = posed.gpos_m
    a, b = bd.body_of(CHARS["giant"].skeleton).limb_m()
    span = np.linalg.norm(p[:, bd.LIMB_END] - p[:, bd.LIMB_ROOT], axis=-1)
    assert np.all(span <= (a + b) * 0.99995)
    assert np.all(np.isfinite(p))


def test_feet_go_where_the_targets_say_and_never_under_the_floor() -> None:
    rep, _ = _encoded("master", seed=7)
    body = bd.body_of(CHARS["kid"].skeleton)
    n = rep.shape[0]
    pos = np.tile([[0.12, 0.0, 0.05], [-0.1, 0.0, -0.15]], (n, 1, 1))
    posed = dc.decode(rep, body, dc.FootTargets(pos, np.ones((n, 2))))
    tb = posed.gpos_m[:, bd.TOE_BASES]
    assert np.allclose(tb[..., [0, 2]], pos[..., [0, 2]], atol=1e-9)
    # The heel: the ankle less its height over the ball on a flat foot.
    heel = posed.gpos_m[:, bd.FEET, 1] + dc._offsets(body.bone_m)[bd.TOE_BASES, 1]
    low = np.minimum(np.minimum(tb[..., 1], posed.gpos_m[:, bd.TOE_TIPS, 1]), heel)
    assert np.allclose(low, dc.FLOOR_CLEARANCE_M, atol=1e-9)
    assert np.any(heel < tb[..., 1] - 0.01)  # some feet stood on their heels here


def test_a_planted_foot_pitched_toes_up_stands_on_its_heel() -> None:
    """Ball held on the floor, a foot pitched 30 degrees toes-up would put the heel 6 cm
    into it (ACCAD's rear foot rocking on its heel in Male2_E6_HookRight): the foot is
    raised until the ankle is as high as on a flat foot."""
    rep, _ = _encoded("master", seed=7)
    body = bd.body_of(CHARS["master"].skeleton)
    rot = np.array(rep.rot)
    rot[:, bd.FEET] = Rotation.from_euler("x", -30, degrees=True).as_quat()  # toes up
    rep = rp.Rep(rep.root_n, rot, rep.spine_n, rep.spine_u, rep.limb_l, rep.limb_alpha)
    n = rep.shape[0]
    pos = np.tile([[0.12, 0.0, 0.05], [-0.1, 0.0, -0.15]], (n, 1, 1))
    posed = dc.decode(rep, body, dc.FootTargets(pos, np.ones((n, 2))))
    flat_ankle_m = dc.FLOOR_CLEARANCE_M - dc._offsets(body.bone_m)[bd.TOE_BASES, 1]
    ankles = posed.gpos_m[:, bd.FEET, 1]
    np.testing.assert_allclose(ankles, np.tile(flat_ankle_m, (n, 1)), atol=1e-9)
    assert np.all(posed.gpos_m[:, bd.TOE_BASES, 1] > dc.FLOOR_CLEARANCE_M + 0.05)


def test_the_spline_returns_its_knots_and_is_linear() -> None:
    u = spline.knots(np.array([0.1, 0.1, 0.12, 0.16]))
    assert np.allclose(spline.weights(u, u), np.eye(5), atol=1e-12)
    w = spline.weights(u, spline.knots(np.array([0.08, 0.12, 0.1, 0.12])))
    assert np.allclose(w.sum(axis=-1), 1.0)


def test_shapes_are_checked() -> None:
    rep, _ = _encoded("master")
    with pytest.raises(ValueError, match="limb_alpha"):
        rp.Rep(rep.root_n, rep.rot, rep.spine_n, rep.spine_u, rep.limb_l, rep.limb_alpha[:, :3])
    with pytest.raises(ValueError, match="weights"):
        dc.FootTargets(np.zeros((2, 3)), np.full(2, 1.5))


def test_a_straight_limbs_swivel_is_carried_between_its_bent_frames() -> None:
    """Bent frames keep their swivel; frames straighter than ``STRAIGHT_RAD`` (noise: here
    jumping by 2 rad) take the unwrapped line between their bent neighbours, held at
    the ends."""
    alpha = np.array([[3.0], [3.1], [1.0], [-1.0], [-2.9], [-2.9]])  # -2.9 is 3.38 unwrapped
    bend = np.deg2rad([[40.0], [40.0], [2.0], [3.0], [40.0], [1.0]])
    got = rp.steady_swivel(alpha, bend)
    np.testing.assert_allclose(np.cos(got), np.cos([[3.0], [3.1], [3.193], [3.287], [3.383],
                                                    [3.383]]), atol=2e-3)  # fmt: skip
    np.testing.assert_allclose(got[[0, 1, 4], 0] % (2 * np.pi), alpha[[0, 1, 4], 0] % (2 * np.pi))
    never = rp.steady_swivel(alpha, np.zeros_like(bend))
    np.testing.assert_array_equal(never, alpha)  # nothing to carry from: kept as it is
