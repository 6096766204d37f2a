"""Captured strikes as the world plays them (issue 11), read with forward kinematics.

Male2_G17_PushKickLeft skips in on the rear foot, kicks, and lands the kicking foot 0.6 m
ahead. Started 0.3 s before contact with the support foot pinned where the guard had it,
the pelvis sank to 0.13-0.17 of its standing height (the rear leg flat on the floor for
1.8 s), a joint went 19.7 cm under the floor and the root popped at 7.6 m/s. Now the
strike starts from a stance (``search.clips.stance_lead``) and the support foot follows the
capture's own steps (``adapt.feet.hold_support``).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from sparring.bench import following
from sparring.bench.live import library
from sparring.server import config
from sparring.server.behaviour.planning import run_now
from sparring.server.behaviour.strike import Planner
from sparring.server.behaviour.world import World
from sparring.server.input.samples import PoseSample
from sparring.server.motion import characters, kinematics
from sparring.server.motion.motion import Motion
from tests.conftest import MOCAP

DT_S = 1 / 60
ORDER_AT_S = 3.0  # the fighter has walked in and settled


@pytest.fixture(scope="module")
def accad(tmp_path_factory: pytest.TempPathFactory) -> Planner:
    return following.database_planner(MOCAP / "accad-male2", tmp_path_factory.mktemp("db"))


def _kick(name: str, plan: Planner) -> tuple[Motion, str]:
    """A head-high left kick ordered at a still user in the band: what was played."""
    cfg = config.load(None, {"record_dir": "", "fighters": [{"id": 0, "character": name}]},
                      environ={})  # fmt: skip
    world = World(cfg, library(), characters.library(), functools.partial(run_now, plan), 0.0)
    f, h = world.fighters[0], characters.library()[name].height_m
    head = np.array([0.0, 0.92 * h, 0.52 * h])
    roots, lrots, clip = [], [], ""
    for k in range(int((ORDER_AT_S + 3.0) / DT_S)):
        t = k * DT_S
        world.offer_sample(PoseSample("head", t, head, following.Q, "osc"))
        if k == int(ORDER_AT_S / DT_S):
            world.order("kick-left", t, 0)
        world.tick(t)
        root, lrot = f.pose(t)
        roots.append(root)
        lrots.append(lrot)
        if f.playing.plan is not None:
            clip = f.playing.plan.clip
    return Motion.from_root(f.character.skeleton, np.array(roots), np.array(lrots), DT_S), clip


@pytest.mark.parametrize("name", ["lanky", "master"])
def test_the_push_kick_keeps_the_body_up_and_on_the_floor(name: str, accad: Planner) -> None:
    motion, clip = _kick(name, accad)
    assert clip == "Male2_G17_PushKickLeft", f"the case is the push kick, the search chose {clip}"
    g = kinematics.positions(motion)
    standing = g[int(1.0 / DT_S) : int(ORDER_AT_S / DT_S), 0, 1].mean()
    strike = g[int(ORDER_AT_S / DT_S) :]
    assert strike[:, 0, 1].min() >= 0.7 * standing, strike[:, 0, 1].min() / standing
    assert strike[..., 1].min() >= -0.01
    root_m_s = np.linalg.norm(np.diff(strike[:, 0], axis=0), axis=-1) / DT_S
    assert root_m_s.max() <= 4.0


def test_the_fighter_ends_where_the_kick_took_it(accad: Planner) -> None:
    motion, _ = _kick("master", accad)
    g = kinematics.positions(motion)
    at = int(ORDER_AT_S / DT_S)
    travel = np.linalg.norm((g[at:, 0] - g[at, 0])[:, [0, 2]], axis=-1)
    # The capture travels 0.6 m; the fighter goes with it (0.58 m here, its steps then
    # take it back to the band), rather than kicking on the spot with its legs dragged.
    assert travel.max() > 0.4, travel.max()
