"""Autonomous mode in the world: the fighter strikes on its own at openings, the supervisor
can still order and can pause it."""

from __future__ import annotations

import numpy as np

from sparring.server.behaviour.world import World
from sparring.server.input.samples import PoseSample
from tests.behaviour.test_world import DT, Q, make_world, settle, still

HEAD = np.array([0.0, 1.6, 1.2])
LOW = {
    "hand_left": HEAD + np.array([-0.2, -0.7, 0.0]),
    "hand_right": HEAD + np.array([0.2, -0.7, 0.0]),
}


def stand(world: World, t0: float, t1: float, at: dict | None = None) -> list:
    """The user stands with the hands down; ``at``: {tick index: action(world, t)}."""
    events = []
    for k in range(round(t0 / DT), round(t1 / DT)):
        t = k * DT
        world.offer_sample(PoseSample("head", t, HEAD, Q, "osc"))
        for name, p in LOW.items():
            world.offer_sample(PoseSample(name, t, p, Q, "osc"))
        if at and k in at:
            at[k](world, t)
        events += world.tick(t).events
    return events


def test_the_fighter_strikes_on_its_own_at_the_open_side_and_lands() -> None:
    world = make_world(spar={"difficulty": 5})
    settle(world, still(tuple(HEAD)))
    world.set_autonomous(True, 6.0)
    events = stand(world, 6.0, 26.0)
    own = [e for e in events if e.kind == "autonomous_order"]
    started = [e for e in events if e.kind == "strike_started"]
    assert len(own) >= 8 and all(e.extra["accepted"] for e in own), [e.reason for e in own]
    assert {e.extra["why"] for e in own} <= {"opening", "combination"}
    assert len(started) == len(own)
    hits = [e.extra["hit"] for e in events if e.kind == "contact"]
    assert sum(hits) >= 0.8 * len(hits)


def test_the_supervisor_pauses_it_and_still_orders() -> None:
    world = make_world(spar={"autonomous": True, "difficulty": 5})
    assert world.snapshot(0.0)["autonomous"] is True  # on from the configuration
    world.set_autonomous(False, 0.0)
    settle(world, still(tuple(HEAD)))
    k0 = round(6.0 / DT)
    order = {k0 + 120: lambda w, t: w.order("punch-right", t, 0)}
    events = stand(world, 6.0, 20.0, order)
    assert not [e for e in events if e.kind == "autonomous_order"]
    started = [e for e in events if e.kind == "strike_started"]
    assert [e.order for e in started] == ["punch-right"]
    assert world.snapshot(20.0)["autonomous"] is False
    world.set_autonomous(True, 20.0)
    events = stand(world, 20.0, 30.0)
    assert [e for e in events if e.kind == "autonomous_order"]
