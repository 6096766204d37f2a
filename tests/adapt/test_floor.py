"""No joint under the floor: the solver's floor for the striking hand or foot, d(t)
ending before a kick lands, and the offline driver's lift over the blends."""

from __future__ import annotations

import numpy as np

from sparring.server.adapt import body as bd
from sparring.server.adapt import feet, offline, pipeline, solve
from sparring.server.adapt.decode import FLOOR_CLEARANCE_M
from sparring.server.library import catalog
from sparring.server.motion import characters, kinematics, quat
from tests.adapt.test_accuracy import BODIES, _natural, _source


def test_a_kick_window_ends_before_the_foot_eases_into_its_landing() -> None:
    planted = np.ones((40, 2), dtype=bool)
    planted[5:30, 0] = False  # the left foot is up from frame 5, lands at 30
    assert pipeline.window("kick-left", planted, 15) == (4, 30 - feet.RAMP_FRAMES)
    assert pipeline.window("kick-left", planted, 28) == (4, 29)  # one frame past contact
    assert pipeline.window("punch-left", planted, 15) == (0, 39)


def test_a_kick_aimed_under_the_floor_stops_at_it_and_is_unreachable() -> None:
    rep, planted, contact = _source("library", "kick-left")
    low = _natural(rep, "kick-left", contact) * np.array([1.0, 0.0, 1.0])  # on the floor
    s = pipeline.adapt(rep, planted, BODIES, "kick-left", low - [0.0, 0.05, 0.0], contact)
    foot = s.gpos_m[..., solve.chain("kick-left").distal, 1]
    assert foot.min() >= FLOOR_CLEARANCE_M - 1e-9
    assert not np.any(s.reachable) and np.all(s.residual_m > 0.05)


def test_above_floor_raises_only_targets_that_would_sink_the_foot() -> None:
    c = solve.chain("kick-right")
    g = np.zeros((2, bd.J, 3))
    g[:, c.distal, 1] = (0.10, 0.05, 0.04)  # ankle, ball, toe tip (the strike point)
    target = np.array([[0.3, 0.0, 0.5], [0.3, 0.5, 0.5]])
    out = solve.above_floor(g, c, target)
    assert out[0, 1] == FLOOR_CLEARANCE_M  # the toe tip, lowest, stops on the floor
    np.testing.assert_array_equal(out[1], target[1])
    np.testing.assert_array_equal(out[:, [0, 2]], target[:, [0, 2]])


def test_lifted_raises_each_frame_by_the_depth_of_its_lowest_joint() -> None:
    skel = characters.library()["kid"].skeleton
    lrot = quat.identity((3, skel.n_joints))
    root = np.tile(skel.offsets_m[0], (3, 1))
    root[1, 1] -= 0.1  # frame 1: the balls of the feet 7.5 cm under the floor
    out = offline.lifted(skel, lrot, root)
    lpos = np.broadcast_to(skel.offsets_m, (3, skel.n_joints, 3)).copy()
    lpos[:, 0] = out
    lowest = kinematics.forward(skel, lrot, lpos)[1][..., 1].min(axis=-1)
    np.testing.assert_allclose(lowest, [0.025, 0.0, 0.025], atol=1e-12)
    np.testing.assert_array_equal(out[[0, 2]], root[[0, 2]])


def test_the_library_kick_never_goes_under_the_floor_offline() -> None:
    name = "kick-middle-left"  # the toe went 6-13 cm under after contact before the fix
    clip = offline.load_clip(name, None)
    contact = int(catalog.clip_info(name).contact_frame or 0)
    char = characters.library()["giant"]
    target = np.array([0.11, 0.63, 0.8])
    out = offline.run(clip, 0, contact, "kick-left", target, char)
    assert kinematics.positions(out.motion)[..., 1].min() >= -1e-9
    assert out.strike.residual_m < 0.01
