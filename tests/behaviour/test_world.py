"""The world tick without sockets: several fighters, tracking loss, dodges, orders mid-step."""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
import pytest

from sparring.bench.live import library, planner
from sparring.protocol import frame as wire
from sparring.server import config
from sparring.server.behaviour.fighter import State
from sparring.server.behaviour.planning import run_now
from sparring.server.behaviour.world import World
from sparring.server.input.samples import PoseSample
from sparring.server.motion import characters

DT = 1 / 60
Q = np.array([0.0, 0.0, 0.0, 1.0])


def make_world(**overrides: object) -> World:
    cfg = config.load(None, {"record_dir": "", **overrides}, environ={})
    return World(cfg, library(), characters.library(), functools.partial(run_now, planner()), 0.0)


def run(
    world: World,
    head: Callable[[float], np.ndarray | None],
    t0: float,
    t1: float,
    at: dict[int, Callable[[World, float], object]] | None = None,
) -> list[wire.Frame | object]:
    frames: list = []
    events: list = []
    for k in range(round(t0 / DT), round(t1 / DT)):
        t = k * DT
        pos = head(t)
        if pos is not None:
            world.offer_sample(PoseSample("head", t, pos, Q, "osc"))
        if at and k in at:
            events.append(("answer", at[k](world, t)))
        out = world.tick(t)
        frames.append(out.frame)
        events.extend(out.events)
    return frames + events


def still(p: tuple[float, float, float]) -> Callable[[float], np.ndarray]:
    return lambda _t: np.array(p)


def settle(world: World, head: Callable[[float], np.ndarray | None], t_s: float = 6.0) -> None:
    run(world, head, 0.0, t_s)
    f = world.fighters[0]
    assert f.state == State.GUARD, f.state


def test_two_fighters_with_their_own_characters() -> None:
    w = make_world(fighters=[{"id": 0, "character": "kid"}, {"id": 3, "character": "giant"}])
    out = run(w, still((0.0, 1.6, 0.0)), 0.0, 1.0)
    frame = [o for o in out if isinstance(o, wire.Frame)][-1]
    assert [f.fighter_id for f in frame.fighters] == [0, 3]
    a, b = (w.fighters[i].root_m for i in (0, 3))
    assert np.linalg.norm(a - b) > 0.8  # side by side, not on top of each other
    out = run(
        w,
        still((0.0, 1.6, 0.0)),
        1.0,
        4.0,
        {int(1.2 / DT): lambda w, t: w.order("punch-left", t, 3)},
    )
    started = [e for e in out if getattr(e, "kind", None) == "strike_started"]
    assert [e.fighter_id for e in started] == [3]


def test_tracking_lost_holds_then_guards_and_refuses_orders() -> None:
    w = make_world()
    head = lambda t: np.array([0.0, 1.6, 0.0]) if t < 2.0 else None  # noqa: E731
    out = run(w, head, 0.0, 2.0)
    out = run(w, head, 2.0, 7.0, {int(3.0 / DT): lambda w, t: w.order("kick-left", t)})
    kinds = [getattr(e, "kind", None) for e in out]
    assert "tracking_lost" in kinds
    answer = next(e[1] for e in out if isinstance(e, tuple))
    assert not answer.accepted and "tracking lost" in answer.reason
    states = [f.fighters[0].state for f in out if isinstance(f, wire.Frame)]
    assert wire.FighterState.HOLDING in states and states[-1] == wire.FighterState.GUARD


def test_a_dodged_strike_misses_the_head_but_hits_the_frozen_target() -> None:
    w = make_world()
    settle(w, still((0.0, 1.6, 0.0)))
    t_order = 6.0
    head = lambda t: np.array([0.0, 1.6, 0.0]) if t < t_order + 0.1 else np.array([0.45, 1.3, 0.0])  # noqa: E731
    out = run(
        w, head, t_order, t_order + 2.5, {int(t_order / DT): lambda w, t: w.order("punch-right", t)}
    )
    contact = next(e for e in out if getattr(e, "kind", None) == "contact")
    assert contact.error_m < 0.01  # the fist reached the frozen target
    assert contact.extra["hit"] is False and contact.extra["head_error_m"] > 0.3  # the user dodged


@pytest.mark.parametrize("order", ["kick-left", "kick-right", "punch-left", "punch-right"])
def test_every_order_hits_a_still_head_in_range(order: str) -> None:
    w = make_world()
    settle(w, still((0.1, 1.55, 0.2)))
    out = run(w, still((0.1, 1.55, 0.2)), 6.0, 8.5, {int(6.0 / DT): lambda w, t: w.order(order, t)})
    started = next(e for e in out if getattr(e, "kind", None) == "strike_started")
    contact = next(e for e in out if getattr(e, "kind", None) == "contact")
    assert started.extra["latency_ms"] <= 1000 * DT + 1e-6  # the next tick
    assert contact.error_m < 0.01, (order, started.extra["clip"], contact.error_m)
    assert any(getattr(e, "kind", None) == "strike_ended" for e in out)


def test_an_order_during_a_step_starts_after_it_from_planted_feet() -> None:
    w = make_world()
    run(w, still((0.0, 1.6, 0.0)), 0.0, 0.5)
    assert w.fighters[0].state == State.MOVING  # walking in from 2 m
    out = run(
        w, still((0.0, 1.6, 0.0)), 0.5, 3.0, {int(0.5 / DT): lambda w, t: w.order("punch-left", t)}
    )
    states = [f.fighters[0].state for f in out if isinstance(f, wire.Frame)]
    first_strike = states.index(wire.FighterState.STRIKING)
    striking = (wire.FighterState.STRIKING, wire.FighterState.RETRACTING)
    end = first_strike + next(i for i, s in enumerate(states[first_strike:]) if s not in striking)
    assert set(states[first_strike:end]) == set(striking)  # no step inside the strike
    assert states[first_strike - 1] in (wire.FighterState.MOVING, wire.FighterState.GUARD)


def test_with_a_walking_user_every_reachable_strike_lands_within_a_centimetre() -> None:
    from sparring.clients.tracker_replay import synthetic

    w = make_world()
    orders = ("kick-left", "kick-right", "punch-left", "punch-right")
    reachable: dict[int, bool] = {}
    errors: dict[int, float] = {}
    for k in range(round(40.0 / DT)):
        t = k * DT
        pos, rot = synthetic.head_pose(t)
        w.offer_sample(PoseSample("head", t, pos, rot, "replay"))
        if k % 150 == 75:
            w.order(orders[(k // 150) % 4], t)
        for e in w.tick(t).events:
            if e.kind == "strike_started":
                reachable[e.extra["order_id"]] = e.extra["reachable"]
            elif e.kind == "contact":
                errors[e.extra["order_id"]] = float(e.error_m)
    assert len(errors) >= 12
    hits = [oid for oid, ok in reachable.items() if ok and oid in errors]
    assert len(hits) >= len(errors) // 2
    assert all(errors[oid] < 0.01 for oid in hits), {oid: errors[oid] for oid in hits}


def test_a_capture_database_drives_the_fighter_like_the_built_in_one(tmp_path: object) -> None:
    from pathlib import Path

    from sparring.server.behaviour.strike import make_planner
    from sparring.server.search import build, dbfile, sources
    from tests.conftest import MOCAP

    folder = MOCAP / "accad-male2"
    clips, height = sources.from_folder(folder)
    path = Path(str(tmp_path)) / "accad.sdb"
    dbfile.save(build.build(clips, height), path)
    cfg = config.load(
        None, {"record_dir": "", "database": str(path), "motions_dir": str(folder)}, environ={}
    )
    w = World(
        cfg, library(), characters.library(), functools.partial(run_now, make_planner(cfg)), 0.0
    )
    head = still((0.1, 1.55, 0.2))
    settle(w, head)
    out = run(
        w,
        head,
        6.0,
        11.0,
        {
            int(6.0 / DT): lambda w, t: w.order("kick-right", t),
            int(8.5 / DT): lambda w, t: w.order("punch-left", t),
        },
    )
    started = [e for e in out if getattr(e, "kind", None) == "strike_started"]
    contacts = [e for e in out if getattr(e, "kind", None) == "contact"]
    assert [e.extra["clip"].startswith("Male2_") for e in started] == [True, True]
    assert len(contacts) == 2 and all(c.error_m < 0.01 for c in contacts), contacts


def test_the_target_can_be_the_centroid_of_the_head_markers() -> None:
    from sparring.server.input.samples import MarkersSample

    w = make_world(tracking={"target_from": "markers"})
    settle(w, still((0.0, 1.6, 0.0)))
    markers = np.array([[0.05, 1.62, 0.0], [-0.05, 1.62, 0.0], [0.0, 1.70, 0.04]])
    w.offer_markers(MarkersSample(6.0, markers, np.arange(3), np.ones(3), "dtrack"))
    answer = w.order("punch-left", 6.0)
    assert answer.accepted
    np.testing.assert_allclose(w.target_m, markers.mean(axis=0))  # not the head body's position
    # Markers gone stale: no target, the order is refused.
    run(w, still((0.0, 1.6, 0.0)), 6.0, 8.5)
    late = w.order("punch-left", 8.5)
    assert not late.accepted and "no target" in (late.reason or "")
