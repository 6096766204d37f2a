"""The synthetic attacker: peak speeds as asked, the right hands, hooks that curve, the guard
between punches, the onset and contact as defined, the reach, one schedule per seed."""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sparring.clients.tracker_replay import attacker
from sparring.clients.tracker_replay.attacker import Attacker, Punch, Settings
from sparring.server.motion import quat

DT = 1e-3  # finite differences at 1 kHz: the speed profile's peak is flat to 1e-4 there
# A master's head in its guard 0.68 m in front of the attacker: in reach of straight punches.
FIGHTER = np.array([0.0, 1.46, Settings().place_m[1] + 0.68])


def still(p: np.ndarray = FIGHTER) -> Callable[[float], np.ndarray]:
    return lambda _t: p


def hand_track(a: Attacker, body: str, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray]:
    """Times ``(N,)`` and a body's positions ``(N, 3)`` sampled at ``DT`` over [t0, t1)."""
    t = np.arange(t0, t1, DT)
    return t, np.array([a.poses_at(float(s))[body][0] for s in t])


def speeds(pos: np.ndarray) -> np.ndarray:
    """``(N - 1,)`` speeds between samples, m/s."""
    return np.linalg.norm(np.diff(pos, axis=0), axis=1) / DT


def thrown(a: Attacker, until_s: float) -> list[Punch]:
    a.poses_at(until_s)
    return [p for p in a.punches if p.end_s < until_s]


def punch_speed(a: Attacker, p: Punch) -> np.ndarray:
    return speeds(hand_track(a, f"hand_{p.hand}", p.start_s, p.end_s)[1])


@pytest.mark.parametrize("speed", [4.0, 6.0, 10.0])
def test_every_punch_peaks_at_the_speed_asked(speed: float) -> None:
    a = Attacker(Settings(seed=2, speed_m_s=speed), still())
    punches = thrown(a, 16.0)
    assert {p.kind for p in punches} == set(attacker.KINDS)
    for p in punches:
        v = punch_speed(a, p)
        assert v.max() == pytest.approx(speed, rel=0.02), p.truth()
        peak_s = p.start_s + DT * (int(np.argmax(v)) + 0.5)
        assert abs(peak_s - p.peak_s) < 0.01


@settings(max_examples=25, deadline=None)
@given(
    speed=st.floats(4.0, 10.0),
    seed=st.integers(0, 2**32 - 1),
    target=st.tuples(st.floats(-0.4, 0.4), st.floats(1.2, 1.8), st.floats(0.4, 1.2)),
)
def test_any_speed_from_4_to_10_m_s_is_the_peak_within_2_percent(
    speed: float, seed: int, target: tuple[float, float, float]
) -> None:
    a = Attacker(Settings(seed=seed, speed_m_s=speed), still(np.array(target)))
    p = thrown(a, 5.0)[0]
    assert punch_speed(a, p).max() == pytest.approx(speed, rel=0.02)
    assert p.stroke.speed_m_s == speed


def test_drawn_speeds_and_rests_stay_in_their_ranges() -> None:
    punches = thrown(Attacker(Settings(seed=5), still()), 60.0)
    assert len(punches) > 20
    assert all(4.0 <= p.stroke.speed_m_s <= 10.0 for p in punches)
    rests = [b.start_s - a.end_s for a, b in itertools.pairwise(punches)]
    assert min(rests) >= 0.8 and max(rests) <= 2.5


def _off_line_m(path: np.ndarray) -> float:
    """Largest distance of a path ``(N, 3)`` from the line through its first and last points."""
    d = (path[-1] - path[0]) / np.linalg.norm(path[-1] - path[0])
    rel = path - path[0]
    return float(np.max(np.linalg.norm(rel - np.outer(rel @ d, d), axis=1)))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_jabs_and_crosses_go_straight_with_their_hand_and_hooks_curve(seed: int) -> None:
    a = Attacker(Settings(seed=seed), still())
    for p in thrown(a, 12.0):
        path = hand_track(a, f"hand_{p.hand}", p.start_s, p.return_s)[1]
        other = "right" if p.hand == "left" else "left"
        assert {"jab": "left", "cross": "right"}.get(p.kind, p.hand) == p.hand
        if p.kind == "hook":
            assert _off_line_m(path) > 0.10  # a horizontal arc, bowed outward
            to_user = quat.inv(quat.yaw_rotation(a.yaw_at(p.start_s)))
            left_m = quat.apply(to_user, path - path[0])[:, 0]  # +X: the user's left
            assert (left_m if p.hand == "left" else -left_m).max() > 0.05
        else:
            assert _off_line_m(path) < 1e-3
        idle = speeds(hand_track(a, f"hand_{other}", p.start_s, p.end_s)[1])
        assert idle.max() < 0.6  # the other hand keeps its guard (turning with the head)
    hooks = {
        p.hand
        for s in range(8)
        for p in thrown(Attacker(Settings(seed=s), still()), 12.0)
        if p.kind == "hook"
    }
    assert hooks == {"left", "right"}


def test_hands_come_back_to_the_guard_and_rest_there_until_the_onset() -> None:
    a = Attacker(Settings(seed=3), lambda t: FIGHTER + np.array([0.15 * np.sin(t), 0.0, 0.0]))
    punches = thrown(a, 14.0)
    previous_end = 0.0
    for p in punches:
        body = f"hand_{p.hand}"
        guard, _ = a.guard(p.end_s + 1e-6, p.hand)
        np.testing.assert_allclose(a.poses_at(p.end_s + 1e-6)[body][0], guard, atol=1e-6)
        np.testing.assert_allclose(a.poses_at(p.start_s)[body][0], a.guard(p.start_s, p.hand)[0])
        t, path = hand_track(a, body, previous_end, p.onset_s)
        resting = speeds(path)
        assert resting.max() < attacker.ONSET_SPEED_M_S  # the onset's definition
        assert resting[t[1:] < p.start_s].max() < 0.05  # only the head's sway before the start
        after = speeds(hand_track(a, body, p.onset_s, p.onset_s + 2 * DT)[1])
        assert after[0] >= attacker.ONSET_SPEED_M_S * 0.99
        previous_end = p.end_s


def test_a_target_in_reach_is_met_and_one_beyond_is_not() -> None:
    near, far = FIGHTER, FIGHTER + np.array([0.0, 0.0, 0.35])
    for target, reached in ((near, True), (far, False)):
        a = Attacker(Settings(seed=2, speed_m_s=6.0), still(target))
        for p in thrown(a, 10.0):
            t, path = hand_track(a, f"hand_{p.hand}", p.start_s, p.end_s)
            gaps = np.linalg.norm(path - target, axis=1)
            assert p.reaches is reached and (p.closest_m < 1e-6) is reached, p.truth()
            assert gaps.min() == pytest.approx(p.closest_m, abs=2e-3)
            assert abs(t[int(np.argmin(gaps))] - p.contact_s) < 0.01
            head = a.poses_at(p.start_s)["head"][0]
            shoulder = attacker.in_user_frame(
                head, a.yaw_at(p.start_s), attacker.SHOULDER_M, p.hand
            )
            assert np.linalg.norm(path - shoulder, axis=1).max() <= attacker.REACH_M + 1e-6
            assert p.start_distance_m == pytest.approx(np.linalg.norm(target - path[0]))


def test_each_punch_aims_at_the_fighter_when_it_starts_and_the_head_faces_it() -> None:
    asked: list[float] = []

    def fighter(t_s: float) -> np.ndarray:
        asked.append(t_s)
        return FIGHTER + np.array([0.3 * np.sin(0.4 * t_s), 0.0, 0.07])

    a = Attacker(Settings(seed=4), fighter)
    punches = thrown(a, 15.0)
    assert asked == [0.0] + [p.start_s for p in a.punches]  # once at t = 0, once a punch
    for p in punches:
        np.testing.assert_allclose(p.target_m, fighter(p.start_s))
        head = a.poses_at(p.start_s)["head"][0]  # aimed from where it was
        forward = quat.apply(a.poses_at(p.end_s)["head"][1], [0.0, 0.0, 1.0])
        to_target = (p.target_m - head)[[0, 2]]
        cos = forward[[0, 2]] @ to_target / np.linalg.norm(to_target)
        assert cos > np.cos(np.deg2rad(0.5))  # turned to face it by the punch's end


def test_the_same_seed_gives_the_same_attack_and_another_seed_another() -> None:
    def run(seed: int, target: np.ndarray) -> tuple[list[dict], np.ndarray]:
        a = Attacker(Settings(seed=seed), still(target))
        samples = [a.poses_at(k / 120) for k in range(1200)]
        poses = [np.concatenate(s[b]) for s in samples for b in attacker.BODIES]
        return [p.truth() for p in a.punches], np.array(poses)

    truth, poses = run(7, FIGHTER)
    again, poses_again = run(7, FIGHTER)
    assert truth == again
    np.testing.assert_array_equal(poses, poses_again)
    other, _ = run(8, FIGHTER)
    assert [p["speed_m_s"] for p in other] != [p["speed_m_s"] for p in truth]
    # The draws do not depend on where the fighter is: the same punches, aimed elsewhere.
    moved, _ = run(7, FIGHTER + np.array([0.2, 0.0, 0.1]))
    for p, q in zip(moved, truth, strict=False):
        assert (p["kind"], p["hand"], p["speed_m_s"]) == (q["kind"], q["hand"], q["speed_m_s"])
        assert p["target_m"] != q["target_m"]


def test_settings_that_cannot_be_are_refused() -> None:
    with pytest.raises(ValueError, match="speed_m_s"):
        Settings(speed_m_s=0.0)
    with pytest.raises(ValueError, match="reach_m"):
        Settings(reach_m=0.2)
    with pytest.raises(ValueError, match="range_m"):
        Settings(range_m=0.1)


@pytest.mark.parametrize("start_gap_m", [0.25, 0.6, 0.9])
def test_with_a_range_it_steps_between_punches_to_throw_from_that_range(start_gap_m: float) -> None:
    """Standing too close, at range, or too far: each punch after the first rest starts with
    the guard fist 0.6 m from the target (0.4 m of step per rest at most), and the user
    stands still while punching and steps at a walker's speed."""
    place = Settings().place_m
    target = np.array([place[0], 1.5, place[1] + start_gap_m + 0.25])
    a = Attacker(Settings(seed=2, range_m=0.6), still(target))
    punches = thrown(a, 16.0)
    assert len(punches) >= 5
    for p in punches:
        gap = float(np.linalg.norm(p.target_m - p.stroke.points_m[0]))
        assert gap == pytest.approx(0.6, abs=0.03), (p.index, gap)  # the sway aside
        heads = hand_track(a, "head", p.start_s, p.end_s)[1]
        assert speeds(heads).max() < 0.06  # only the sway
    heads = hand_track(a, "head", 0.0, 16.0)[1]
    assert speeds(heads).max() < 1.3
    # facing the target, the head moved back (too close), stayed (at range) or came in
    moved = float(heads[-1][2] - heads[0][2])
    assert np.sign(round(moved, 1)) == np.sign(round(start_gap_m - 0.6, 1)), moved
