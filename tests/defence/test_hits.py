"""Touches on the fighter's body: the zone a fist meets, on the guard pose of every character."""

from __future__ import annotations

import numpy as np
import pytest

from sparring.bench.live import library
from sparring.server.behaviour.clips import anchored, on_character
from sparring.server.defence import hits
from sparring.server.motion import characters, kinematics

CHARACTERS = characters.library()


def guard_joints(name: str) -> np.ndarray:
    lib = library()
    motion = on_character(anchored(lib.clips["guard"].motion), lib.actor, CHARACTERS[name])
    return kinematics.positions(motion)[0]


def test_segment_distance_by_hand() -> None:
    a = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    b = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])  # a segment, and a point
    d = hits.segment_distance(np.array([0.5, 0.3, 0.4]), a, b)
    np.testing.assert_allclose(d, [0.5, np.sqrt(0.25 + 0.09 + 0.16)])
    assert hits.segment_distance(np.array([2.0, 0.0, 0.0]), a[:1], b[:1])[0] == pytest.approx(1.0)


@pytest.mark.parametrize("name", sorted(CHARACTERS))
def test_the_zones_of_the_guard(name: str) -> None:
    c = CHARACTERS[name]
    shape = hits.shape_of(c.skeleton.names, c.height_m)
    g = guard_joints(name)
    names = c.skeleton.names
    head = hits.head_centre(shape, g)
    s = c.height_m / hits.ACTOR_HEIGHT_M
    skull = head[1] - g[names.index("Head")][1]  # above the skull's base joint
    assert 0.05 * s < skull < 0.12 * s, skull
    cases = {
        "head": head,
        "trunk": 0.5 * (g[names.index("Hips")] + g[names.index("Spine2")]),
        "arm": 0.5 * (g[names.index("RightForeArm")] + g[names.index("RightFist")]),
        "leg": 0.5 * (g[names.index("LeftLeg")] + g[names.index("LeftFoot")]),
    }
    for zone, point in cases.items():
        found = hits.touch(shape, g, point)
        assert found is not None and found.depth_m > 0.0, zone
        if zone != "arm":  # the guard's forearms are in front of the face and chest
            assert found.zone == zone, (zone, found)
    forward = np.array([0.0, 0.0, 1.0])  # the guard faces +Z
    assert hits.touch(shape, g, head + 0.4 * forward) is None
    assert hits.touch(shape, g, head + np.array([0.0, 0.4, 0.0])) is None
