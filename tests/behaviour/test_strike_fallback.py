"""The live planner's fallback (``adapt.fallback``) on a real capture database: a strike
whose best clip misses a motion-quality target is played from the next, or refused; and
the world answers a refused order with its reason, the fighter in guard."""

from __future__ import annotations

import pickle
from concurrent.futures import Future

import numpy as np
import pytest

from sparring.bench.live import library
from sparring.server import cli, config
from sparring.server.adapt import fallback, offline
from sparring.server.behaviour.fighter import State
from sparring.server.behaviour.planning import PlanningWorker
from sparring.server.behaviour.strike import Planner, PlanRequest, StrikePlan, make_planner
from sparring.server.behaviour.world import World
from sparring.server.motion import characters
from tests.behaviour.test_world import DT, run, settle, still
from tests.conftest import MOCAP

KID = characters.library()["kid"]
LONGLEGS = characters.library()["longlegs"]
#: Issue 11's grid (bench.quality.targets): the kid's head-high right kick, longlegs'
#: chest-high left punch.
KICK = np.array([-0.12, 0.83, 0.54])
PUNCH = np.array([0.0, 1.268, 0.581])


@pytest.fixture(scope="module")
def bandai(tmp_path_factory: pytest.TempPathFactory) -> config.Config:
    path = tmp_path_factory.mktemp("bandai") / "bandai.npz"
    argv = ["db", "build", str(MOCAP / "bandai-namco-1"), "--mirror", "--out", str(path)]
    assert cli.main(argv) == 0
    return config.load(None, {"record_dir": "", "database": str(path)}, environ={})


def _guard(character: characters.Character = KID) -> tuple[np.ndarray, np.ndarray]:
    lrot, root, _ = offline.guard_on(character, 1)
    return root[0], lrot[0]


def test_a_clip_whose_support_foot_slides_is_passed_over_for_the_next(
    bandai: config.Config,
) -> None:
    """Played as the world plays it (faded in, at 60 Hz, feet held), punch_normal_001's
    support foot slides 4 cm under longlegs: its mirrored twin is played instead."""
    plan = make_planner(bandai).plan("punch-left", PUNCH, _guard(LONGLEGS), LONGLEGS)
    [passed] = plan.rejected
    assert passed.clip == "dataset-1_punch_normal_001"
    assert any(m.startswith("support_skating_m ") for m in passed.misses), passed
    assert plan.clip == "dataset-1_punch_normal_002~mirror"
    assert plan.reachable and plan.predicted_error_m < 0.01


def test_the_only_right_kick_flipping_an_elbow_is_refused_across_the_planning_process(
    bandai: config.Config,
) -> None:
    """Bandai's one right kick folds the kid's knee from straight at contact, its foot
    past 15 m/s at 60 Hz (its mirror is a left kick): the order is refused, and the
    refusal crosses the planning process's pipe whole."""
    worker = PlanningWorker(bandai)
    try:
        job = PlanRequest("plan", KID, "kick-right", KICK, _guard())
        with pytest.raises(fallback.RefusedError) as refused:
            worker.submit(job).result(timeout=120)
    finally:
        worker.shutdown()
    [tried] = refused.value.rejected
    assert tried.clip == "dataset-1_kick_normal_001" and refused.value.order == "kick-right"
    assert any(m.startswith("peak_joint_speed_m_s ") for m in tried.misses), tried
    assert str(refused.value).startswith("no clip for kick-right meets the motion-quality")


def test_a_refusal_pickles_with_its_reasons() -> None:
    e = fallback.RefusedError("kick-left", [fallback.Rejected("a", ("flips 1 (<= 0)",))])
    back = pickle.loads(pickle.dumps(e))
    assert type(back) is fallback.RefusedError and str(back) == str(e)
    assert back.rejected == e.rejected and back.order == "kick-left"


class _Refusing(Planner):
    """The built-in planner, whose every kick-right is refused as a database's could be."""

    def plan(self, order: str, target_root_m, pose_root, character) -> StrikePlan:
        if order == "kick-right":
            raise fallback.RefusedError(order, [fallback.Rejected("k", ("flips 2 (<= 0)",))])
        return super().plan(order, target_root_m, pose_root, character)


def test_the_world_answers_a_refused_order_with_its_reason_and_stays_in_guard() -> None:
    from sparring.bench.live import planner

    base = planner()
    refusing = _Refusing(base.db, base.clip, base.search_config)

    def submit(job: PlanRequest) -> Future[StrikePlan]:
        done: Future[StrikePlan] = Future()
        try:
            done.set_result(job.run(refusing))  # type: ignore[arg-type]
        except Exception as exc:
            done.set_exception(exc)
        return done

    cfg = config.load(None, {"record_dir": ""}, environ={})
    w = World(cfg, library(), characters.library(), submit, 0.0)
    head = still((0.1, 1.55, 0.2))
    settle(w, head)
    answers = []
    out = run(w, head, 6.0, 8.0, {
        int(6.1 / DT): lambda w, t: answers.append(w.order("kick-right", t)),
        int(6.5 / DT): lambda w, t: answers.append(w.order("punch-left", t)),
    })  # fmt: skip
    refused = [e for e in out if getattr(e, "kind", "") == "order_refused"]
    assert len(refused) == 1 and refused[0].order == "kick-right"
    assert refused[0].reason == "refused: no clip for kick-right meets the motion-quality " \
        "targets: k misses flips 2 (<= 0)"  # fmt: skip
    assert w.strikes_refused == 1 and w.plans_failed == 0
    started = [e for e in out if getattr(e, "kind", "") == "strike_started"]
    assert [e.order for e in started] == ["punch-left"]  # the next order is struck
    assert w.fighters[0].state in (State.STRIKING, State.GUARD)
