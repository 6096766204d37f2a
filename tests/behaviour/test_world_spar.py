"""The user strikes back, in the world without sockets: seen coming, then a hit or a miss.

The user stands still in front of the fighter and punches at the fighter's head at
6 m/s (120 Hz samples between 60 Hz ticks); a fighter that does not defend is hit
once per punch that reaches, flinches, and keeps its feet where they were.
"""

from __future__ import annotations

import numpy as np

from sparring.server.behaviour.world import World
from sparring.server.defence import hits
from sparring.server.input.samples import PoseSample
from tests.behaviour.test_world import DT, Q, make_world, settle, still
from tests.defence.punches import punch

HEAD = np.array([0.0, 1.6, 1.2])


def fist_guard(world: World) -> np.ndarray:
    """The user's right fist in guard: 25 cm in front of the chin, towards the fighter."""
    towards = world.fighters[0].root_m - HEAD
    towards[1] = 0.0
    return HEAD + 0.25 * towards / np.linalg.norm(towards) + [0.15, -0.1, 0.0]


def throw(world: World, t0: float, end_m: np.ndarray) -> tuple[list, float]:
    """One punch from the guard to ``end_m`` starting at ``t0``: the events and its onset."""
    t, pos, onset = punch(fist_guard(world), end_m, 6.0, begin_s=0.1)
    events, k_tick = [], round(t0 / DT)
    for ti, p in zip(t0 + t, pos, strict=True):
        while k_tick * DT <= ti:
            world.offer_sample(PoseSample("head", k_tick * DT, HEAD, Q, "osc"))
            events += world.tick(k_tick * DT).events
            k_tick += 1
        world.offer_sample(PoseSample("hand_right", float(ti), p, Q, "osc"))
    return events, t0 + onset


def kinds(events: list) -> list[str]:
    spar = ("strike_incoming", "fighter_hit", "strike_blocked")
    return [e.kind for e in events if e.kind in spar]


def test_a_punch_to_the_head_is_seen_then_lands_and_the_fighter_flinches() -> None:
    world = make_world()
    settle(world, still(tuple(HEAD)))
    world.offer_sample(PoseSample("hand_right", 6.0, fist_guard(world), Q, "osc"))
    world.tick(6.0)
    fighter = world.fighters[0]
    target = world.partner.spar.targets_m(0)[0]
    feet = [fighter.character.skeleton.index(n) for n in ("LeftToeBase", "RightToeBase")]
    before = fighter.joints_world(6.0)
    events, onset = throw(world, 6.0, target + 0.3 * (target - fist_guard(world)))
    assert kinds(events) == ["strike_incoming", "fighter_hit"], kinds(events)
    seen, hit = (e for e in events if e.kind in ("strike_incoming", "fighter_hit"))
    assert seen.t_s - onset <= 0.05 and seen.extra["target"] == "head"
    assert hit.extra["zone"] == "head" and hit.extra["speed_m_s"] > 3.0
    assert world.partner.spar.counts[0].summary() == {
        "incoming": 1,
        "hits_taken": {"head": 1, "trunk": 0, "leg": 0},
        "blocked": 0,
    }
    after = fighter.joints_world(hit.t_s + 0.07)  # at the flinch's peak
    shape = hits.shape_of(fighter.character.skeleton.names, fighter.character.height_m)
    moved = hits.head_centre(shape, after) - hits.head_centre(shape, before)
    push = np.asarray(hit.extra["direction"])
    assert moved @ push / np.linalg.norm(push) > 0.05  # the head gives way along the blow
    np.testing.assert_allclose(after[feet], before[feet], atol=0.01)


def test_a_punch_that_stops_short_is_seen_but_does_not_land() -> None:
    world = make_world()
    settle(world, still(tuple(HEAD)))
    world.offer_sample(PoseSample("hand_right", 6.0, fist_guard(world), Q, "osc"))
    world.tick(6.0)
    target = world.partner.spar.targets_m(0)[0]
    start = fist_guard(world)
    short = start + (target - start) * 0.6  # out of reach
    events, _ = throw(world, 6.0, short)
    assert kinds(events) == ["strike_incoming"], kinds(events)
    assert world.partner.spar.counts[0].hits_taken["head"] == 0
