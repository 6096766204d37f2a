"""The JSON state: each fighter's head where its shown pose has it, read without side effects."""

from __future__ import annotations

import numpy as np

from sparring.protocol import frame as wire
from sparring.server.behaviour import views
from sparring.server.motion import kinematics
from sparring.server.motion.skeleton import Skeleton
from tests.behaviour.test_world import DT, make_world, run, still


def _head_from_frame(skeleton: Skeleton, fighter: wire.FighterFrame) -> np.ndarray:
    """The Head joint of a streamed pose, by forward kinematics as any client would do it."""
    lpos = skeleton.offsets_m.copy()
    lpos[0] = fighter.root_position_m
    lrot = np.asarray(fighter.local_rotations, dtype=np.float64)
    gpos = kinematics.forward(skeleton, lrot, lpos)[1]
    return np.asarray(gpos[skeleton.index("Head")])


def test_the_state_gives_each_fighter_the_head_of_the_pose_it_showed() -> None:
    w = make_world(fighters=[{"id": 0, "character": "master"}, {"id": 2, "character": "kid"}])
    frames = [o for o in run(w, still((0.0, 1.6, 0.0)), 0.0, 3.0) if isinstance(o, wire.Frame)]
    t_last = frames[-1].server_time_s
    state = w.snapshot(t_last + 0.5 * DT)  # between two ticks, as the HTTP API reads it
    for shown, fighter in zip(frames[-1].fighters, state["fighters"], strict=True):
        f = w.fighters[fighter["id"]]
        head = np.array(fighter["head_m"])
        np.testing.assert_allclose(head, _head_from_frame(f.character.skeleton, shown), atol=1e-5)
        height = f.character.height_m
        assert 0.78 * height < head[1] < 0.88 * height  # the top of the neck, crouched in guard
        assert np.hypot(*(head - shown.root_position_m)[[0, 2]]) < 0.25  # above its hips


def test_reading_the_state_between_ticks_changes_no_pose() -> None:
    quiet, read = make_world(), make_world()
    user = still((0.2, 1.6, -0.1))
    for k in range(round(2.5 / DT)):
        t0, t1 = k * DT, (k + 1) * DT
        a, b = run(quiet, user, t0, t1)[0], run(read, user, t0, t1)[0]
        assert isinstance(a, wire.Frame) and isinstance(b, wire.Frame)
        views.snapshot(read, t0 + 0.3 * DT)
        views.snapshot(read, t0 + 0.7 * DT)
        for fa, fb in zip(a.fighters, b.fighters, strict=True):
            np.testing.assert_array_equal(fa.local_rotations, fb.local_rotations)
            np.testing.assert_array_equal(fa.root_position_m, fb.root_position_m)
