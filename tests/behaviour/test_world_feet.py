"""What the live fighter plays, read as a body: planted feet hold through guard, steps,
turns, strikes and every blend, on every character (forward kinematics on the poses the
world streamed, measured by ``sparring.server.quality``)."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from sparring.bench import following
from sparring.server.adapt import footing
from sparring.server.behaviour import locomotion
from sparring.server.motion import characters, kinematics, legs
from sparring.server.motion.motion import Motion
from sparring.server.quality import figures

DT = following.DT_S
SECONDS = 60.0  # issue 12: a session of at least a minute
ROOT_SPEED_MAX_M_S = 4.0  # issue 11 (the kicks' pelvis turn snapped at 5.2-5.7 m/s before
# the solver paced it over the strike)


@functools.cache
def session(name: str) -> tuple[Motion, np.ndarray, np.ndarray, np.ndarray]:
    """The fighter's streamed poses while the synthetic user walks and circles, with an
    order every 2.5 s (``bench.following.session``): the whole session as one motion at the
    tick rate, and ``(F, 2)`` whether the playing clip had each foot planted, and per tick
    the angle between the fighter's facing and the user and the user's floor distance from
    the hips (NaN while striking)."""
    s = following.session(name, SECONDS)
    return s.motion, s.planted, s.off_rad, s.away_m


def played(name: str) -> Motion:
    return session(name)[0]


NAMES = sorted(characters.library())


@pytest.mark.parametrize("name", NAMES)
def test_a_foot_the_clip_plants_does_not_move(name: str) -> None:
    """While a clip has a foot planted (after the first frame of the plant), its ball stays
    on its spot: through cross-fades, turning steps and the blends into and out of strikes.
    Settling steps (guard, out of stance) are the one exception, and they lift the foot."""
    motion, planted, *_ = session(name)
    balls = kinematics.positions(motion)[:, legs.leg_joints(motion.skeleton)[:, 3]]
    held = planted[1:] & planted[:-1]
    step = np.linalg.norm(np.diff(balls[..., [0, 2]], axis=0), axis=-1)  # on the floor
    lifted = balls[1:, :, 1] > footing.BALL_FLOOR_M + 0.01  # off the floor (a strike's dip
    # to 0.7 cm, under the standing ball, once made every standing frame count as lifted)
    assert held.sum() > 0.5 * held.size
    # Exact but for the first or last frame of a plant, where the clip's foot touches
    # down or peels off (a few millimetres, more in a step hurried past its clip's pace:
    # under 3 mm at its own); over a whole plant, under a centimetre.
    assert np.median(step[held & ~lifted]) < 1e-9
    assert step[held & ~lifted].max() < 6e-3, step[held & ~lifted].max()
    runs = np.cumsum(~held, axis=0)  # one id per plant and foot
    for side in range(2):
        moved = step[:, side] * (held[:, side] & ~lifted[:, side])
        per_plant = np.bincount(runs[:, side], weights=moved)
        assert per_plant.max() < 0.01, per_plant.max()


@pytest.mark.parametrize("name", NAMES)
def test_planted_feet_do_not_skate(name: str) -> None:
    """Issue 12: at most 1 cm per contact (p99 over contacts) and 2 cm at worst. Measured:
    p99 0.48-0.88 cm, worst 0.68-1.36 cm (the worst a heel peeling off the floor as its foot
    lifts, which the contact rule still counts for a frame or two)."""
    q = figures.measure_motion(played(name))
    assert sum(q.contacts) >= 12, q.contacts  # it stood, stepped and struck
    assert q.skating_p99_m <= 0.01, q.skating_p99_m
    assert q.worst_skating_m <= 0.02, q.skating_m


@pytest.mark.parametrize("name", NAMES)
def test_the_body_stays_a_body(name: str) -> None:
    q = figures.measure_motion(played(name))
    assert q.lowest_joint_m >= -0.01, (q.lowest_joint, q.lowest_frame)
    assert q.lowest_heel_m >= -0.01, q.lowest_heel_m  # no sole under the floor
    assert q.pelvis_ratio >= 0.7
    assert q.peak_joint_speed_m_s <= 15.0, q.fastest_joint
    assert q.root_speed_m_s <= ROOT_SPEED_MAX_M_S, q.root_speed_m_s
    assert q.bone_change_m < 1e-9
    assert q.n_flips == 0, q.flips


@pytest.mark.parametrize("name", NAMES)
def test_the_fighter_keeps_facing_a_user_who_circles(name: str) -> None:
    """Turning in place in the guard (fighter.TURN_RAD_S), and steps that turn in their first
    ``playing.STEP_TURN_SHARE`` (0.4) and whose end yaw follows the user as they go: with an
    order every 2.5 s, the user is within 20 degrees of the facing shown, seen from where the
    body is (its hips), 0.98-0.99 of the time the fighter is not striking (issue 12 asks 0.9).
    Steps that turned over their whole length gave 0.81-0.96 (the kid, stepping back and to
    the side from a user close in, lagged most); measured from the fighter's place between
    steps, 0.69-0.86 (0.45-0.67 when only the guard turned, 0.20-0.35 when only steps did)."""
    off = session(name)[2][int(3.0 / DT) :]  # after the first approach
    off = off[~np.isnan(off)]
    assert np.mean(off < np.deg2rad(20.0)) >= 0.9


@pytest.mark.parametrize("name", NAMES)
def test_the_fighter_keeps_the_user_in_its_striking_band(name: str) -> None:
    """Steps of any length (a forward or back step stretched 0.5-1.5 times its clip's to
    bring the user back to the band's middle, re-stretched as they walk on), started once
    the user is 0.7 of the half-band off the middle, chained once both feet are down, played
    1.25-2 times their pace at the character's cadence, and a strike's recovery cut short by
    a step after a user who moved off (``behaviour.stepping``): the user's head is inside the
    band (``locomotion.band_m``), seen from the hips, over the minute, 0.905-0.94 of the time
    the fighter is not striking (the kid least); issue 12 asks 0.9. Over four minutes (the
    user's path from 0, 7, 15 and 23 s on): 0.92-0.93 per character, the worst minute 0.897.
    Fixed steps, only hurried: 0.79-0.88; at the clips' own pace: 0.50-0.76."""
    away = session(name)[3][int(3.0 / DT) :]
    away = away[~np.isnan(away)]
    near, far = locomotion.band_m(characters.library()[name].height_m)
    assert np.mean((away >= near) & (away <= far)) >= 0.9
