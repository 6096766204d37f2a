"""The world tick when something under it fails: a planner that cannot take a job, a
fighter whose step raises. One refused order or one reported error, never a stuck
fighter or a tick that stops producing frames."""

from __future__ import annotations

from concurrent.futures import Future
from concurrent.futures.process import BrokenProcessPool

import numpy as np

from sparring.bench.live import library, planner
from sparring.server import config
from sparring.server.behaviour.fighter import State
from sparring.server.behaviour.planning import run_now
from sparring.server.behaviour.strike import PlanRequest, StrikePlan
from sparring.server.behaviour.world import World
from sparring.server.motion import characters
from tests.behaviour.test_world import DT, run, settle, still

HEAD = still((0.1, 1.55, 0.2))


class Planning:
    """A submit that works, or raises as a dead planning process's pool does."""

    def __init__(self) -> None:
        self.dead = False

    def __call__(self, job: PlanRequest) -> Future[StrikePlan]:
        if self.dead:
            raise BrokenProcessPool("A child process terminated abruptly")
        return run_now(planner(), job)


def _world(submit: Planning, **overrides: object) -> World:
    cfg = config.load(None, {"record_dir": "", **overrides}, environ={})
    return World(cfg, library(), characters.library(), submit, 0.0)


def _kinds(out: list[object]) -> list[str]:
    return [e.kind for e in out if hasattr(e, "kind")]


def test_a_planner_that_cannot_take_the_job_refuses_the_order_at_once() -> None:
    planning = Planning()
    w = _world(planning)
    settle(w, HEAD)
    planning.dead = True
    answers = []
    out = run(w, HEAD, 6.0, 7.0, {
        int(6.1 / DT): lambda w, t: answers.append(w.order("punch-left", t)),
        int(6.5 / DT): lambda w, t: answers.append(w.order("kick-right", t)),
    })  # fmt: skip
    assert [a.accepted for a in answers] == [False, False]
    assert all(a.reason.startswith("planning failed: BrokenProcessPool") for a in answers)
    assert _kinds(out).count("order_refused") == 2
    assert not w.preparing(0) and w.fighters[0].state == State.GUARD
    assert w.plans_failed == 2


def test_a_plan_deferred_by_a_step_that_cannot_be_submitted_is_refused_by_event() -> None:
    planning = Planning()
    w = _world(planning)
    settle(w, HEAD)
    far = still((0.1, 1.55, 1.6))  # the fighter steps after the head...
    run(w, far, 6.0, 6.3)
    assert w.fighters[0].state == State.MOVING
    answer = w.order("punch-left", 6.3)  # ...so the plan waits for the step's end
    assert answer.accepted and w.preparing(0)
    planning.dead = True
    out = run(w, far, 6.3, 8.0)
    refused = [e for e in out if getattr(e, "kind", None) == "order_refused"]
    assert len(refused) == 1 and refused[0].extra["order_id"] == answer.order_id
    assert refused[0].reason.startswith("planning failed: BrokenProcessPool")
    assert not w.preparing(0)


def test_a_fighter_whose_step_raises_goes_back_to_guard_and_the_others_go_on() -> None:
    w = _world(Planning(), fighters=[{"id": 0}, {"id": 1, "character": "kid"}])
    settle(w, HEAD)
    assert w.order("kick-right", 6.0, 0).accepted
    run(w, HEAD, 6.0, 6.3)
    assert w.fighters[0].state == State.STRIKING
    calls = []

    def broken(*_args: object, **_kwargs: object) -> list[str]:
        calls.append(1)
        raise IndexError("frame 97 of a 60-frame clip")

    w.fighters[0].update = broken  # type: ignore[method-assign]
    before = w.frame_id
    out = w.tick(6.3)
    assert [(where, type(exc).__name__) for where, exc in out.errors] == [
        ("fighter 0", "IndexError")
    ]
    assert w.fighters[0].state == State.GUARD and w.frame_id == before + 1
    assert [f.fighter_id for f in out.frame.fighters] == [0, 1]  # the frame still holds both
    del w.fighters[0].update  # the fault goes: the fighter plays its guard
    out2 = w.tick(6.3 + DT)
    assert not out2.errors and np.all(np.isfinite(out2.frame.fighters[0].root_position_m))
    assert w.order("punch-left", 6.4, 0).accepted  # no strike left half-running


def test_a_character_change_mid_strike_without_a_planner_keeps_the_strike() -> None:
    planning = Planning()
    w = _world(planning)
    settle(w, HEAD)
    assert w.order("kick-right", 6.0).accepted
    run(w, HEAD, 6.0, 6.3)
    planning.dead = True
    assert w.set_character("giant", 6.3).accepted  # re-adaptation skipped, not a 500
    out = run(w, HEAD, 6.3, 8.0)
    assert "contact" in _kinds(out) or "strike_ended" in _kinds(out)
