"""Incoming strikes: detected early, once per punch, and not when the user only walks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sparring.clients.tracker_replay import attacker
from sparring.server.defence import incoming
from tests.defence.punches import punch

HEAD = np.array([0.0, 1.6, 0.0])  # the fighter's head centre
TRUNK = np.array([0.0, 1.25, 0.0])
TARGETS = np.stack((HEAD, TRUNK))
GUARD = np.array([0.15, 1.5, 0.6])  # the user's fist, 0.6 m from the fighter's head


def detections(t: np.ndarray, pos: np.ndarray, body_vel: np.ndarray | None = None) -> list:
    """Run the watch over samples as the server does (window, body motion taken out)."""
    watch, found = incoming.IncomingWatch(), []
    for k in range(len(t)):
        keep = t[: k + 1] >= t[k] - incoming.WINDOW_S
        vel = incoming.velocity(t[: k + 1][keep], pos[: k + 1][keep])
        if body_vel is not None:
            vel = vel - body_vel
        now = incoming.LimbNow("hand_right", float(t[k]), pos[k], vel)
        threat = watch.update(now, TARGETS)
        if threat is not None:
            found.append(threat)
    return found


@pytest.mark.parametrize("speed", [4.0, 6.0, 10.0])
def test_a_punch_at_the_head_is_seen_within_50_ms_of_its_onset(speed: float) -> None:
    rng = np.random.default_rng(int(speed))
    t, pos, onset = punch(GUARD, HEAD + np.array([0.0, 0.0, 0.05]), speed)
    pos = pos + rng.normal(0.0, 0.001, pos.shape)  # 1 mm tracker noise
    (threat,) = detections(t, pos)
    assert threat.target == "head"
    assert 0.0 < threat.t_s - onset <= 0.050, threat.t_s - onset
    arrives_s = t[np.argmax(np.linalg.norm(pos - HEAD, axis=1) < 0.06)]
    assert threat.miss_m < 0.1
    assert 0.0 < arrives_s - threat.t_s <= threat.time_to_contact_s  # an upper bound


def test_a_body_punch_is_aimed_at_the_trunk() -> None:
    t, pos, _ = punch(np.array([0.1, 1.2, 0.6]), TRUNK + np.array([0, 0, 0.12]), 6.0)
    (threat,) = detections(t, pos)
    assert threat.target == "trunk"


def test_walking_in_with_the_hands_up_is_not_a_strike() -> None:
    t = np.arange(0.0, 1.0, 1 / 120)
    walk = np.array([0.0, 0.0, -1.4])  # the whole user closes at 1.4 m/s
    pos = GUARD + np.array([0.0, 0.0, 0.4]) + t[:, None] * walk
    assert detections(t, pos, body_vel=walk) == []


@pytest.mark.parametrize(
    "end",
    [
        GUARD + np.array([0.9, 0.0, 0.0]),  # sideways, away from the fighter
        GUARD + np.array([0.0, 0.0, 0.4]),  # pulled back
        GUARD + np.array([0.0, 0.9, 0.0]),  # raised over the head
    ],
)
def test_a_hand_moving_fast_elsewhere_is_not_incoming(end: np.ndarray) -> None:
    t, pos, _ = punch(GUARD, end, 6.0)
    assert detections(t, pos) == []


def test_two_punches_are_two_detections() -> None:
    t1, p1, _ = punch(GUARD, HEAD, 6.0, begin_s=0.2, hold_s=0.0)
    t2, p2, _ = punch(HEAD, GUARD, 3.0, begin_s=0.0, hold_s=0.2)  # back to guard
    t3, p3, _ = punch(GUARD, HEAD, 6.0, begin_s=0.2, hold_s=0.2)
    t = np.concatenate((t1, t1[-1] + 1 / 120 + t2, t1[-1] + t2[-1] + 2 / 120 + t3))
    assert len(detections(t, np.concatenate((p1, p2, p3)))) == 2


@given(
    st.lists(st.floats(-2, 2), min_size=3, max_size=3),
    st.lists(st.floats(-10, 10), min_size=3, max_size=3),
    st.integers(2, 8),
)
def test_velocity_is_exact_on_straight_motion(p0: list, v: list, n: int) -> None:
    t = 3.0 + np.arange(n) / 120
    pos = np.array(p0) + (t - 3.0)[:, None] * np.array(v)
    np.testing.assert_allclose(incoming.velocity(t, pos), v, atol=1e-6)


def test_velocity_of_one_sample_is_zero() -> None:
    assert not incoming.velocity(np.array([1.0]), np.zeros((1, 3))).any()


@pytest.mark.parametrize("speed", [4.0, 6.0, 10.0])
@pytest.mark.parametrize("kind", ["jab", "cross", "hook"])
def test_the_synthetic_attacker_s_punches_are_seen_within_50_ms(kind: str, speed: float) -> None:
    """Punches of ``sparring-replay --synthetic attacker`` (hooks curve in from the side:
    their straight path misses the head by 30-40 cm until the end) at 120 Hz."""
    target = np.array([0.0, 1.45, 0.3])  # the fighter's head, about 0.6 m from the fist
    att = attacker.Attacker(attacker.Settings(seed=0, speed_m_s=speed), lambda _t: target)
    t = np.arange(0.0, 40.0, 1 / 120)
    poses = [att.poses_at(x) for x in t]
    punches = [p for p in att.punches if p.kind == kind and p.end_s < t[-1]][:3]
    assert punches
    for p in punches:
        body = f"hand_{p.hand}"
        k = slice(int(np.searchsorted(t, p.onset_s)) - 12, int(np.searchsorted(t, p.end_s)))
        hand = np.array([poses[i][body][0] for i in range(k.start, k.stop)])
        head = np.array([poses[i]["head"][0] for i in range(k.start, k.stop)])
        body_vel = incoming.velocity(t[k][-4:], head[-4:])  # the head barely moves
        targets = np.stack((target, target - np.array([0.0, 0.35, 0.0])))
        found = detections_at(t[k], hand, targets, body_vel)
        assert len(found) == 1, (p.kind, len(found))
        assert 0.0 < found[0].t_s - p.onset_s <= 0.05, found[0].t_s - p.onset_s


def detections_at(
    t: np.ndarray, pos: np.ndarray, targets: np.ndarray, body_vel: np.ndarray
) -> list:
    watch, found = incoming.IncomingWatch(), []
    for k in range(len(t)):
        keep = t[: k + 1] >= t[k] - incoming.WINDOW_S
        vel = incoming.velocity(t[: k + 1][keep], pos[: k + 1][keep]) - body_vel
        threat = watch.update(incoming.LimbNow("hand", float(t[k]), pos[k], vel), targets)
        if threat is not None:
            found.append(threat)
    return found


def test_turning_to_face_the_fighter_with_the_hands_up_is_not_a_strike() -> None:
    """The user turns on the spot at 4 rad/s: the fist in guard, 0.3 m from the head,
    sweeps at 1.2 m/s, all of it the body's turn (``body_velocity``), so nothing comes."""
    head = np.array([0.0, 1.6, 0.75])
    t = np.arange(0.0, 0.5, 1 / 120)
    yaw = np.pi - 1.0 + 4.0 * t  # sweeping across the fighter, who is at -Z
    arm = np.stack((0.3 * np.sin(yaw), np.full_like(t, -0.1), 0.3 * np.cos(yaw)), axis=1)
    fist = head + arm
    watch, found = incoming.IncomingWatch(), []
    for k in range(len(t)):
        keep = slice(max(0, k - 3), k + 1)
        own = incoming.velocity(t[keep], fist[keep])
        turn = incoming.rate(t[keep], yaw[keep])
        vel = own - incoming.body_velocity(fist[k], head, np.zeros(3), turn)
        threat = watch.update(incoming.LimbNow("hand_right", float(t[k]), fist[k], vel), TARGETS)
        found += [threat] if threat is not None else []
    assert found == []
    assert np.linalg.norm(own) > 1.1  # what the rule would have judged without the turn


def test_the_body_velocity_of_a_turn_by_hand() -> None:
    v = incoming.body_velocity(np.array([1.0, 0.0, 0.0]), np.zeros(3), np.zeros(3), 2.0)
    np.testing.assert_allclose(v, [0.0, 0.0, -2.0])  # +Y turns +X towards -Z
    assert incoming.rate(np.array([0.0, 0.1]), np.array([1.0, 1.5])) == pytest.approx(5.0)
