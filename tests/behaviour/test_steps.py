"""Steps of any length: a forward or backward step is stretched to bring the user back to the
middle of the band, re-stretched while they keep walking, and a strike's recovery gives way
to a step when the user has moved out of reach (``behaviour.fighter``). Read on the body."""

from __future__ import annotations

import numpy as np
import pytest

from sparring.server.behaviour import locomotion, stepping
from sparring.server.behaviour.clips import root_travel_m
from sparring.server.behaviour.fighter import State
from sparring.server.behaviour.world import World
from sparring.server.input.samples import PoseSample
from sparring.server.motion import characters, kinematics, legs
from sparring.server.motion.motion import Motion
from sparring.server.quality import figures
from tests.behaviour.test_world import DT, Q, make_world, settle, still

HEAD = (0.0, 1.6, 0.0)


def _placed(name: str, distance_m: float) -> World:
    """A world whose fighter stands in guard ``distance_m`` in front of a still head."""
    world = make_world(fighters=[{"id": 0, "character": name}])
    settle(world, still(HEAD))
    f = world.fighters[0]
    t = 6.0
    f.place(np.array([0.0, 0.0, distance_m]), np.pi, t)
    return world


def _play(world: World, head, t0: float, t1: float) -> tuple[list, Motion]:
    """Ticks from ``t0`` to ``t1`` with the head at ``head(t)``: the events and the played
    motion."""
    f = world.fighters[0]
    events, roots, lrots = [], [], []
    for k in range(round(t0 / DT), round(t1 / DT)):
        t = k * DT
        world.offer_sample(PoseSample("head", t, np.asarray(head(t)), Q, "osc"))
        events += world.tick(t).events
        root, lrot = f.pose(t)
        roots.append(root)
        lrots.append(lrot)
    skel = world.fighters[0].character.skeleton
    return events, Motion.from_root(skel, np.array(roots), np.array(lrots), DT)


def _mid(name: str) -> float:
    return float(np.mean(locomotion.band_m(characters.library()[name].height_m)))


def _half(name: str) -> float:
    near, far = locomotion.band_m(characters.library()[name].height_m)
    return 0.5 * (far - near)


@pytest.mark.parametrize("name", ["kid", "master", "giant"])
@pytest.mark.parametrize("off", [0.8, 1.6])
def test_a_step_brings_a_still_user_back_to_the_middle_of_the_band(name: str, off: float) -> None:
    """The user a little or well beyond the band's middle (``off`` half-widths): one step
    forward as long as it takes, not the clip's fixed length, and the fighter ends within
    2 cm of the middle."""
    off_m = off * _half(name)
    world = _placed(name, _mid(name) + off_m)
    f = world.fighters[0]
    _play(world, still(HEAD), 6.0, 6.0 + 2 * DT)
    assert f.playing.kind == "step" and f.playing.stretch is not None
    clip_m = float(np.linalg.norm(root_travel_m(f.playing.motion)[[0, 2]]))
    assert f.playing.stretch == pytest.approx(np.clip(off_m / clip_m, *stepping.STRETCH), abs=0.02)
    _, played = _play(world, still(HEAD), 6.0 + 2 * DT, 8.0)
    assert f.state == State.GUARD
    if off_m / clip_m <= stepping.STRETCH[1]:
        assert float(np.hypot(*f.root_m[[0, 2]])) == pytest.approx(_mid(name), abs=0.02)
    q = figures.measure_motion(played)
    assert q.worst_skating_m <= 0.01 and q.lowest_joint_m >= -0.01 and q.n_flips == 0


def test_no_step_while_the_user_stays_near_the_middle() -> None:
    world = _placed("master", _mid("master") + 0.9 * locomotion.TRIGGER_SHARE * _half("master"))
    f = world.fighters[0]
    _play(world, still(HEAD), 6.0, 7.0)
    assert f.state == State.GUARD and f.playing.kind == "guard"


def test_a_step_after_a_user_still_walking_lengthens_without_a_jump() -> None:
    """The user walks off at 0.6 m/s as the step starts: its stretch grows, never faster
    than ``stepping.RESTRETCH_PER_S``, and the root shown moves on smoothly (no jump in a tick)."""
    name = "master"
    world = _placed(name, _mid(name) + 0.15)

    def walking(t: float) -> np.ndarray:
        return np.array(HEAD) - [0.0, 0.0, 0.6 * max(t - 6.0, 0.0)]

    f = world.fighters[0]
    stretches, roots = [], []
    for k in range(round(6.0 / DT), round(6.6 / DT)):
        t = k * DT
        world.offer_sample(PoseSample("head", t, walking(t), Q, "osc"))
        world.tick(t)
        roots.append(f.pose(t)[0])
        if f.playing.kind == "step":
            stretches.append(f.playing.stretch)
    assert len(stretches) > 10 and stretches[-1] > stretches[0] + 0.1
    assert np.max(np.abs(np.diff(stretches))) <= stepping.RESTRETCH_PER_S * DT + 1e-9
    speed = np.linalg.norm(np.diff(np.array(roots)[:, [0, 2]], axis=0), axis=1) / DT
    assert speed.max() < 2.0, speed.max()
    assert np.max(np.abs(np.diff(speed))) * (1 / DT) < 40.0  # m/s^2: no jolt


def test_restretching_keeps_the_root_where_it_is() -> None:
    world = _placed("kid", _mid("kid") + 0.2)
    f = world.fighters[0]
    _play(world, still(HEAD), 6.0, 6.2)
    p = f.playing
    assert p.kind == "step"
    before = f._unfaded_pose(6.2)[0]
    p.restretch(6.2, 1.4)
    np.testing.assert_allclose(f._unfaded_pose(6.2)[0], before, atol=1e-12)
    assert p.end_m()[2] != pytest.approx(before[2])


def _strike_then(name: str, head) -> tuple[list, Motion, World]:
    world = _placed(name, _mid(name))
    _play(world, still(HEAD), 6.0, 6.5)
    world.order("punch-right", 6.5)
    events, played = _play(world, head, 6.5, 9.0)
    return events, played, world


def _times(events: list, kind: str) -> list[float]:
    return [e.t_s for e in events if e.kind == kind]


@pytest.mark.parametrize("name", ["kid", "master", "lanky"])
def test_a_user_backing_off_after_a_punch_is_followed_before_its_recovery_ends(name: str) -> None:
    """As the punch lands the user backs off 0.4 m: the fighter steps after them once the
    punch is ``STEP_OUT_AFTER_S`` past contact rather than standing through the recovery
    (the same punch at a user who stays plays on 0.1 s longer at least), the strike ends
    (``strike_ended``), and the body stays a body through the change: feet held, nothing
    under the floor or too fast."""

    def backing(t: float) -> np.ndarray:
        u = float(np.clip((t - 6.7) / 0.4, 0.0, 1.0))
        return np.array(HEAD) - [0.0, 0.0, 0.4 * (3 * u**2 - 2 * u**3)]

    events, played, _ = _strike_then(name, backing)
    still_events, _, _ = _strike_then(name, still(HEAD))
    contact, ended = _times(events, "contact")[0], _times(events, "strike_ended")[0]
    assert _times(still_events, "contact")[0] == pytest.approx(contact)
    assert ended < _times(still_events, "strike_ended")[0] - 0.1, (contact, ended)
    assert ended >= contact + stepping.STEP_OUT_AFTER_S - 1e-9
    q = figures.measure_motion(played)
    assert q.worst_skating_m <= 0.01, q.skating_m
    assert q.lowest_joint_m >= -0.01 and q.n_flips == 0
    assert q.peak_joint_speed_m_s <= 15.0 and q.root_speed_m_s <= 4.0
    balls = kinematics.positions(played)[:, legs.leg_joints(played.skeleton)[:, 3]]
    assert balls[..., 1].max() < 0.25  # a step, not a jump


def test_cadence_goes_as_the_square_root_of_the_legs() -> None:
    assert locomotion.cadence(1.0) == 1.0
    assert locomotion.cadence(0.25) == pytest.approx(2.0)
    assert locomotion.cadence(0.79) > 1.1 > 1.0 > locomotion.cadence(1.14) > 0.9


@pytest.mark.parametrize("share", [0.5, 0.99])
def test_inside_the_trigger_no_step(share: float) -> None:
    near, far = locomotion.band_m(1.75)
    d = 0.5 * (near + far) + share * locomotion.TRIGGER_SHARE * 0.5 * (far - near)
    choice = locomotion.choose_step(np.zeros(3), 0.0, np.array([0.0, 1.6, d]), 1.75)
    assert choice.step is None


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_past_the_trigger_a_step_as_long_as_the_way_back(sign: float) -> None:
    near, far = locomotion.band_m(1.75)
    mid, half = 0.5 * (near + far), 0.5 * (far - near)
    off = 0.5 * (1.0 + locomotion.TRIGGER_SHARE) * half
    d = mid + sign * off
    choice = locomotion.choose_step(np.zeros(3), 0.0, np.array([0.0, 1.6, d]), 1.75)
    assert choice.step == ("step-forward" if sign > 0 else "step-back")
    assert choice.length_m == pytest.approx(off)
    assert near < d < far  # it starts while the user is still in the band
