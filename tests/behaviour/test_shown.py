"""A plan as the world shows it (``behaviour.shown``): the fade in, its length, the feet."""

from __future__ import annotations

import numpy as np
import pytest

from sparring.bench.live import planner
from sparring.server.adapt import footing, offline
from sparring.server.behaviour import shown
from sparring.server.motion import characters, kinematics
from sparring.server.quality import figures

GIANT = characters.library()["giant"]


@pytest.mark.parametrize(("gap_m", "lead_s", "fade_s"), [
    (0.3, 1.0, shown.MIN_S),  # a small gap: the shortest fade
    (0.9, 1.0, 0.3),  # 0.9 m at FADE_M_S 3 m/s
    (0.9, 0.3, shown.LEAD_SHARE * 0.3),  # ... but over before contact
])  # fmt: skip
def test_the_fade_is_as_long_as_the_largest_gap_needs(gap_m: float, lead_s: float,
                                                      fade_s: float) -> None:  # fmt: skip
    start = np.zeros((5, 3))
    first = start.copy()
    first[3] = [0.0, gap_m, 0.0]
    assert shown.blend_in_s(start, first, lead_s) == pytest.approx(fade_s)


@pytest.fixture(scope="module")
def kick() -> tuple:
    lrot, root, _ = offline.guard_on(GIANT, 1)
    plan = planner().plan("kick-left", np.array([0.12, 1.0, 0.9]), (root[0], lrot[0]), GIANT)
    return plan, (root[0], lrot[0])


def test_the_faded_plan_starts_at_the_pose_shown_and_ends_as_the_plan(kick: tuple) -> None:
    plan, _ = kick
    m = plan.motion
    start = (m.lpos_m[-1, 0] + [0.05, 0.0, -0.03], m.lrot[-1])  # the kick's end, a bit aside
    f = shown.faded(m, start, 0.2)
    g, gp = kinematics.positions(f), kinematics.positions(m)
    assert np.allclose(g[0], kinematics.pose_positions(m.skeleton, *start), atol=1e-9)
    after = int(np.ceil(0.2 / m.frame_time_s))
    assert np.allclose(g[after:], gp[after:], atol=1e-9)
    gap = np.linalg.norm(g - gp, axis=-1).max(axis=1)
    assert np.all(np.diff(gap[: after + 1]) <= 1e-9)  # the offset only ever shrinks


def test_the_planted_feet_stay_put_through_the_fade(kick: tuple) -> None:
    plan, _ = kick
    m = plan.motion
    start = (m.lpos_m[0, 0] + [0.06, 0.0, 0.04], m.lrot[0])  # the body shown 7 cm aside
    planted = footing.contacts(m)
    held = kinematics.positions(shown.on_feet(shown.faded(m, start, 0.3), planted))
    balls = held[:, [m.skeleton.index("LeftToeBase"), m.skeleton.index("RightToeBase")]]
    first = int(np.ceil(footing.LAND_S / m.frame_time_s))  # once the plant has landed
    for side in range(2):
        run = np.flatnonzero(planted[first:, side]) + first
        run = run[: np.argmax(np.diff(run) > 1) + 1] if np.any(np.diff(run) > 1) else run
        drift = np.linalg.norm((balls[run, side] - balls[run[0], side])[:, [0, 2]], axis=-1)
        assert drift.max() < 1e-3, (side, drift.max())
    assert held[..., 1].min() > -0.01


def test_a_strike_from_a_body_far_from_its_start_fades_in_slower(kick: tuple) -> None:
    """Ordered from mid-kick (the leg out at contact), the next kick's first frame is
    0.6 m away: its fade grows with the gap, and the body moves slower than it would
    over the shortest fade."""
    plan, _ = kick
    m = plan.motion
    k = plan.contact_frame
    mid = (m.lpos_m[k, 0] * [0, 1, 0], m.lrot[k])  # the kick's pose at contact, on the spot
    again = planner().plan("kick-left", np.array([0.15, 1.2, 0.8]), mid, GIANT)
    start_m = kinematics.pose_positions(GIANT.skeleton, *mid)
    gap = np.linalg.norm(start_m - shown.first_positions(again.motion), axis=-1).max()
    lead_s = again.contact_frame * again.motion.frame_time_s
    want = min(gap / shown.FADE_M_S, shown.LEAD_SHARE * lead_s)
    assert gap > 0.5 and again.blend_in_s == pytest.approx(want) and want > shown.MIN_S
    assert again.blend_in_s == shown.blend_in_s(start_m, shown.first_positions(again.motion),
                                                lead_s)  # fmt: skip

    def peak(fade_s: float) -> float:
        seen = shown.faded(again.motion, mid, fade_s)
        return float(figures.speeds_m_s(kinematics.positions(seen), m.frame_time_s).max())

    own = figures.speeds_m_s(kinematics.positions(again.motion), m.frame_time_s).max()
    assert peak(again.blend_in_s) < peak(shown.MIN_S)
    # smoothstep's steepest slope is 1.5 / length; the plan's own speed adds to it
    assert peak(again.blend_in_s) <= own + 1.5 * gap / again.blend_in_s + 1e-6


def test_a_plan_sampled_at_the_tick_rate_is_what_the_fighter_plays(kick: tuple) -> None:
    plan, _ = kick
    m = plan.motion
    ticks, near = shown.at_rate(m, 60.0)
    assert ticks.frame_time_s == pytest.approx(1 / 60) and len(near) == len(ticks.lrot)
    assert len(near) == int(np.floor(m.duration_s * 60 + 1e-9)) + 1
    g, gm = kinematics.positions(ticks), kinematics.positions(m)
    np.testing.assert_allclose(g[::2], gm[: len(g[::2])], atol=1e-9)  # every other tick a frame
    assert np.all(near[::2] == np.arange(len(g[::2])))
    # central differences over 30 Hz frames average two frames: the ticks show the peak
    peak_ticks = figures.speeds_m_s(g, 1 / 60).max()
    assert peak_ticks >= figures.speeds_m_s(gm, m.frame_time_s).max() - 1e-9
