"""Footing: a planted foot stays on its spot while the body moves, leaves it without a pop,
and steps back into the guard's stance."""

from __future__ import annotations

import numpy as np
import pytest

from sparring.server.adapt import footing
from sparring.server.motion import characters, legs, quat

SKEL = characters.library()["master"].skeleton
DT = 1 / 60


def _pose(x_m: float, above_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Knees bent, the balls ``above_m`` over their standing height."""
    lrot = quat.identity((SKEL.n_joints,))
    for side in legs.SIDES:
        lrot[SKEL.index(side + "UpLeg")] = quat.from_axis_angle(np.array([1.0, 0, 0]), -0.3)
        lrot[SKEL.index(side + "Leg")] = quat.from_axis_angle(np.array([1.0, 0, 0]), 0.6)
    low = _balls((np.array([0.0, 1.0, 0.0]), lrot))[0, 1]
    return np.array([x_m, 1.0 + footing.BALL_FLOOR_M - low + above_m, 0.0]), lrot


def _balls(pose: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    return legs.feet_now(legs.forward(SKEL, *pose), SKEL)[0]


def test_a_foot_planted_over_the_floor_comes_down_onto_it_where_it_is() -> None:
    """A clip's plant is detected as its foot comes down: held there, it would hover."""
    f, both = footing.Footing(), np.array([True, True])
    start = _balls(f.apply(SKEL, _pose(0.0, 0.015), both, 0.0, False))
    heights = []
    for k in range(1, int(footing.LAND_S / DT) + 3):
        held = _balls(f.apply(SKEL, _pose(0.0, 0.015), both, k * DT, False))
        np.testing.assert_allclose(held[:, [0, 2]], start[:, [0, 2]], atol=1e-9)
        heights.append(held[0, 1])
    assert heights[-1] == pytest.approx(footing.BALL_FLOOR_M, abs=1e-6)
    steps = -np.diff([start[0, 1], *heights])
    assert np.all(steps >= -1e-9) and steps.max() < 0.01  # down, never a jump


def test_a_planted_foot_holds_while_the_body_slides_under_it() -> None:
    f = footing.Footing()
    start = _balls(f.apply(SKEL, _pose(0.0), np.array([True, True]), 0.0, False))
    for k in range(1, 6):  # the clip slides the whole body 1 cm a tick
        held = _balls(f.apply(SKEL, _pose(0.01 * k), np.array([True, True]), k * DT, False))
        np.testing.assert_allclose(held, start, atol=1e-9)


def test_a_lifted_foot_joins_the_clip_without_a_jump() -> None:
    f = footing.Footing()
    f.apply(SKEL, _pose(0.0), np.array([True, True]), 0.0, False)
    f.apply(SKEL, _pose(0.04), np.array([True, True]), DT, False)  # held 4 cm behind
    prev, moves = _balls(f.apply(SKEL, _pose(0.04), np.array([False, True]), 2 * DT, False)), []
    for k in range(3, 3 + int(footing.RELEASE_S / DT) + 2):
        now = _balls(f.apply(SKEL, _pose(0.04), np.array([False, True]), k * DT, False))
        moves.append(np.linalg.norm(now[0] - prev[0]))
        prev = now
    np.testing.assert_allclose(prev[0], _balls(_pose(0.04))[0], atol=1e-9)  # on the clip
    assert max(moves) < 0.02 and sum(moves) > 0.035  # it went the 4 cm, in small steps


def test_out_of_stance_in_the_guard_takes_a_lifted_step() -> None:
    f = footing.Footing()
    f.apply(SKEL, _pose(0.0), np.array([True, True]), 0.0, True)
    heights, k = [], 1
    while k * DT < 2 * footing.SETTLE_S + 0.1:  # the guard now stands 10 cm to the side
        heights.append(_balls(f.apply(SKEL, _pose(0.1), np.array([True, True]), k * DT, True)))
        k += 1
    end = heights[-1]
    np.testing.assert_allclose(end, _balls(_pose(0.1)), atol=1e-9)  # both feet in stance
    lift = np.array(heights)[..., 1].max(axis=0) - end[:, 1]
    assert np.all(lift > 0.5 * footing.SETTLE_LIFT_M)  # each foot stepped, not slid


def test_a_strike_lifting_a_foot_mid_settle_takes_it_over_without_a_freeze() -> None:
    """A settling step cut short: the clip (a kick, no longer the guard) lifts the foot,
    which goes on from where the step had it to the clip's foot, every tick. Finishing
    the step first held a kicking foot at the step's landing for 3 ticks, then whipped it
    to the kick at 17.8 m/s."""
    f, k = footing.Footing(), 1
    f.apply(SKEL, _pose(0.0), np.array([True, True]), 0.0, True)
    while not any(foot.settling for foot in f._feet):  # the guard now stands 10 cm aside
        f.apply(SKEL, _pose(0.1), np.array([True, True]), k * DT, True)
        k += 1
    side = next(i for i, foot in enumerate(f._feet) if foot.settling)
    for _ in range(round(0.5 * footing.SETTLE_S / DT)):  # half way through the step
        prev = _balls(f.apply(SKEL, _pose(0.1), np.array([True, True]), k * DT, True))
        k += 1
    planted = np.array([True, True])
    planted[side] = False
    moves, gaps = [], []
    for j in range(1, 16):  # the kick's clip lifts the foot 1.5 cm a tick, body and all
        clip = _pose(0.1, 0.015 * j)
        now = _balls(f.apply(SKEL, clip, planted, k * DT, False))
        moves.append(float(np.linalg.norm(now[side] - prev[side])))
        gaps.append(float(np.linalg.norm(now[side] - _balls(clip)[side])))
        prev, k = now, k + 1
    assert not f._feet[side].settling
    assert min(moves) > 0.005 and max(moves) < 0.03  # it moves every tick, never whips
    assert gaps[-1] < 1e-6 and np.all(np.diff(gaps) <= 1e-9)  # onto the clip, ever nearer


def test_a_release_with_a_known_swing_lasts_most_of_it() -> None:
    """A foot leaving a spot 4 cm off the clip's, the clip planting it again in 0.5 s: the
    offset fades over ``RELEASE_SHARE`` of the swing, not in 0.1 s."""
    f, swing = footing.Footing(), np.array([0.5, 0.0])
    f.apply(SKEL, _pose(0.0), np.array([True, True]), 0.0, False)
    f.apply(SKEL, _pose(0.04), np.array([True, True]), DT, False)
    balls = [_balls(f.apply(SKEL, _pose(0.04), np.array([False, True]), k * DT, False, 1.0,
                            swing))[0] for k in range(2, 2 + round(0.5 / DT))]  # fmt: skip
    behind = np.abs(np.array(balls)[:, 0] - _balls(_pose(0.04))[0, 0])
    k_done = int(np.argmax(behind < 1e-9))
    assert k_done * DT == pytest.approx(footing.RELEASE_SHARE * 0.5, abs=2 * DT)
    assert np.max(np.abs(np.diff(np.array(balls)[:, 0]))) < 0.004  # never whipped across


def test_until_planted_counts_clip_seconds_to_the_next_plant() -> None:
    flags = np.array([[1, 1], [0, 1], [0, 1], [1, 0], [1, 0]], dtype=bool)
    np.testing.assert_allclose(footing.until_planted(flags, 0.0, 0.1), [0.0, 0.0])
    np.testing.assert_allclose(footing.until_planted(flags, 0.1, 0.1), [0.2, 0.0])
    np.testing.assert_allclose(footing.until_planted(flags, 0.3, 0.1), [0.0, 0.2])  # never


def _swung(angle_rad: float) -> tuple[np.ndarray, np.ndarray]:
    """The pose with the left leg swung out sideways (about the body's forward axis)."""
    root, lrot = _pose(0.0)
    hip = SKEL.index("LeftUpLeg")
    lrot[hip] = quat.mul(quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), angle_rad), lrot[hip])
    return root, lrot


@pytest.mark.parametrize("stretch", [0.6, 1.4])
def test_a_stretched_swing_carries_the_foot_stretch_times_as_far(stretch: float) -> None:
    """The clip swings the left foot out from the root by some 8 cm; in a step stretched
    ``stretch`` times, the foot goes ``stretch`` times as far from where it lifted, and lands
    (is planted again) where it was carried, not back where the clip has it. The swing
    counts from the first frame the clip has the foot lifted."""
    f = footing.Footing()
    f.apply(SKEL, _swung(0.0), np.array([True, True]), 0.0, False)
    lifted = _balls(_swung(0.012))[0]
    for k in range(1, 11):
        out = f.apply(SKEL, _swung(0.012 * k), np.array([False, True]), k * DT, False, stretch)
    clip = _balls(_swung(0.12))[0]
    assert abs(clip[0] - lifted[0]) > 0.07
    want = lifted[[0, 2]] + stretch * (clip - lifted)[[0, 2]]
    np.testing.assert_allclose(_balls(out)[0, [0, 2]], want, atol=1e-3)
    landed = _balls(f.apply(SKEL, _swung(0.12), np.array([True, True]), 11 * DT, False, stretch))
    held = _balls(f.apply(SKEL, _swung(0.12), np.array([True, True]), 12 * DT, False, 1.0))
    np.testing.assert_allclose(landed[0, [0, 2]], want, atol=1e-3)
    np.testing.assert_allclose(held[0, [0, 2]], landed[0, [0, 2]], atol=1e-9)


def test_the_hips_come_down_gradually_for_a_held_foot_out_of_reach() -> None:
    """Both feet held, the clip's body rises 12 cm, out of reach of the feet: with
    ``lower_hips`` the root comes down towards them, at most ``DROP_M_S`` and in all at most
    ``MAX_DROP_M``, and the feet stay on their spots; without it the root is the clip's."""
    both = np.array([True, True])
    for lower in (True, False):
        f = footing.Footing()
        start = _balls(f.apply(SKEL, _pose(0.0), both, 0.0, False, lower_hips=lower))
        roots = []
        for k in range(1, 30):
            pose = _pose(0.0, 0.12)
            out = f.apply(SKEL, pose, both, k * DT, False, lower_hips=lower)
            roots.append(pose[0][1] - out[0][1])
        drops = np.array(roots)
        if not lower:
            np.testing.assert_array_equal(drops, 0.0)
            continue
        assert drops[-1] == pytest.approx(footing.MAX_DROP_M)  # it needed more than that
        assert np.diff(np.r_[0.0, drops]).max() <= footing.DROP_M_S * DT + 1e-12
        np.testing.assert_allclose(_balls(out)[:, [0, 2]], start[:, [0, 2]], atol=0.02)


def test_a_foot_far_from_the_clips_catches_up_no_faster_than_a_swing() -> None:
    """A foot leaving a spot 0.6 m from where the clip has it, the swing's length unknown:
    it makes the distance up over ``gap / RELEASE_M_S`` (0.2 s), not ``RELEASE_S`` (0.1 s,
    15-20 m/s at its peak, seen stepping out of a captured kick)."""
    f = footing.Footing()
    f.apply(SKEL, _pose(0.0), np.array([True, True]), 0.0, False)
    f.apply(SKEL, _pose(0.6), np.array([True, True]), DT, False)
    balls = np.array([_balls(f.apply(SKEL, _pose(0.6), np.array([False, True]), k * DT, False))[0]
                      for k in range(2, 2 + round(0.4 / DT))])  # fmt: skip
    behind = np.abs(balls[:, 0] - _balls(_pose(0.6))[0, 0])
    k_done = int(np.argmax(behind < 1e-9))
    assert k_done * DT >= 0.6 / footing.RELEASE_M_S - DT
    peak_m_s = np.max(np.abs(np.diff(balls[:, 0]))) / DT
    assert peak_m_s <= 2.0 * footing.RELEASE_M_S  # the smoothstep's peak is 1.875 x the mean


@pytest.mark.parametrize("pitch_rad", [0.0, -0.4])
def test_a_free_foot_under_the_floor_is_raised_onto_it(pitch_rad: float) -> None:
    """A foot neither held nor planted by the clip, 3 cm into the floor (a blend's offset
    at a kick's lift-off), flat or pitched toes-up: it comes up until neither its ball nor
    its heel (the ankle less its flat-foot height over the ball) is under the floor."""
    root, lrot = _pose(0.0)
    ankle, ball_j = SKEL.index("LeftFoot"), SKEL.index("LeftToeBase")
    lrot[ankle] = quat.mul(lrot[ankle], quat.from_axis_angle(np.array([1.0, 0, 0]), pitch_rad))
    flat_heel = footing.BALL_FLOOR_M - SKEL.offsets_m[ball_j, 1]

    def under_m(pose: tuple[np.ndarray, np.ndarray]) -> float:
        gpos = legs.forward(SKEL, *pose)[1]
        return min(gpos[ball_j, 1] - footing.BALL_FLOOR_M, gpos[ankle, 1] - flat_heel)

    root = root - [0.0, 0.03 + under_m((root, lrot)), 0.0]
    assert under_m((root, lrot)) == pytest.approx(-0.03)
    free = np.array([False, False])
    out = footing.Footing().apply(SKEL, (root, lrot), free, 0.0, False)
    assert under_m(out) == pytest.approx(0.0, abs=1e-6)
    right = _balls((root, lrot))[1]  # raised where it was across the floor
    got = _balls(footing.Footing().apply(SKEL, (root, lrot), free, 0.0, False))[1]
    np.testing.assert_allclose(got[[0, 2]], right[[0, 2]], atol=1e-6)
