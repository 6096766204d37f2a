"""The user strikes back, in the world without sockets: seen coming, then a hit or a miss.

The user stands still in front of the fighter and punches at the fighter's head at
6 m/s (120 Hz samples between 60 Hz ticks); a fighter that does not defend is hit
once per punch that reaches, flinches, and keeps its feet where they were.
"""

from __future__ import annotations

import numpy as np

from sparring.protocol.messages import Event
from sparring.server.behaviour.world import World
from sparring.server.defence import hits
from sparring.server.input.samples import PoseSample
from tests.behaviour.test_world import DT, Q, make_world, run, settle, still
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
        "hits_given": 0,
        "misses_given": 0,
        "defences": {"started": 1, "skipped": 0},  # started, too late from 25 cm away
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


def test_the_fighters_own_strikes_count_as_hits_and_misses_given() -> None:
    """A punch at a still head hits it, the next one the user dodges: one of each, as the
    ``contact`` events say, in the state's ``spar`` (zeros before any)."""
    world = make_world()
    head = (0.1, 1.55, 0.2)
    settle(world, still(head))
    assert world.snapshot(6.0)["fighters"][0]["spar"] == {
        "incoming": 0, "hits_taken": {"head": 0, "trunk": 0, "leg": 0}, "blocked": 0,
        "hits_given": 0, "misses_given": 0, "defences": {"started": 0, "skipped": 0},
    }  # fmt: skip
    order = {round(6.0 / DT): lambda w, t: w.order("punch-right", t)}
    out = run(world, still(head), 6.0, 8.5, order)
    dodge_s = 8.6  # the head leaves as soon as the target is frozen
    order = {round(8.5 / DT): lambda w, t: w.order("punch-right", t)}
    away = lambda t: np.array(head) + ([0.45, -0.25, 0.0] if t >= dodge_s else 0.0)  # noqa: E731
    out += run(world, away, 8.5, 11.0, order)
    hits = [e.extra["hit"] for e in out if isinstance(e, Event) and e.kind == "contact"]
    assert hits == [True, False], hits
    spar = world.snapshot(11.0)["fighters"][0]["spar"]
    assert (spar["hits_given"], spar["misses_given"]) == (1, 1)
    assert spar == world.partner.spar.counts[0].summary()
