"""A session exported as BVH is what the world streamed: FK of the file equals the poses."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from sparring.bench.live import library, planner
from sparring.server import config
from sparring.server.behaviour.planning import run_now
from sparring.server.behaviour.world import World
from sparring.server.export import Recorder, resample
from sparring.server.input.samples import PoseSample
from sparring.server.motion import bvh, characters, kinematics, quat

DT = 1 / 60


def test_the_exported_file_replays_the_streamed_poses(tmp_path: Path) -> None:
    cfg = config.load(None, {"record_dir": ""}, environ={})
    world = World(cfg, library(), characters.library(), functools.partial(run_now, planner()), 0.0)
    rec, shown = Recorder(), []
    for k in range(180):
        t = k * DT
        world.offer_sample(PoseSample("head", t, np.array([0.3, 1.6, 0.2]), quat.identity(), "osc"))
        if k == 60:
            world.order("kick-left", t, 0)
        if k == 120:
            world.set_character("giant", t, 0)
        frame = world.tick(t).frame
        rec.add(world, t, frame.frame_id)
        f = world.fighters[0]
        lpos = f.character.skeleton.offsets_m.copy()
        lpos[0] = f.pose(t)[0]
        shown.append(kinematics.forward(f.character.skeleton, f.pose(t)[1], lpos)[1])
    first, second = rec.write(tmp_path, 60.0)
    assert (first.stem, second.stem) == ("fighter0-01-master", "fighter0-02-giant")
    gpos = kinematics.positions(bvh.read(first))
    assert len(gpos) == 120
    np.testing.assert_allclose(gpos, np.array(shown[:120]), atol=2e-6)  # the BVH's 6 decimals


def test_resampling_puts_off_grid_ticks_back_on_the_rate() -> None:
    t = np.array([0.0, 0.5 / 60, 1 / 60, 2 / 60])  # an extra tick between two deadlines
    roots = np.array([[0.0, 0, 0], [0.5, 0, 0], [1.0, 0, 0], [2.0, 0, 0]])
    lrots = np.broadcast_to(quat.identity(), (4, 3, 4)).copy()
    root, lrot = resample(t, roots, lrots, 60.0)
    np.testing.assert_allclose(root[:, 0], [0.0, 1.0, 2.0])
    assert lrot.shape == (3, 3, 4)
