"""The flinch: smooth in and out, the upper body gives way along the blow, feet untouched."""

from __future__ import annotations

import numpy as np

from sparring.bench.live import library
from sparring.server.defence import hits, react
from sparring.server.motion import kinematics


def test_the_envelope_rises_and_recovers_smoothly() -> None:
    t = np.linspace(-0.1, 0.6, 701)
    e = np.array([react.envelope(x) for x in t])
    assert e[0] == 0.0 and e[-1] == 0.0 and e.max() == 1.0
    assert np.abs(np.diff(e)).max() < 0.03  # no jump at 1 ms steps
    assert t[np.argmax(e)] == np.round(react.RISE_S, 3)


def test_the_head_goes_with_the_blow_and_the_legs_stay() -> None:
    guard = library().clips["guard"].motion
    skel = guard.skeleton
    lrot, lpos = guard.lrot[0], guard.lpos_m[0]
    push = np.array([0.0, 0.0, -1.0])  # a blow from the front pushes the head back (-Z)
    times = np.arange(0.0, 0.5, 1 / 120)
    poses = np.stack([react.flinch(skel.names, lrot, push, "head", t) for t in times])
    gpos = kinematics.forward(skel, poses, lpos)[1]
    head = hits.head_centre(hits.shape_of(skel.names, 1.75), gpos)
    moved = head - head[0]
    peak = int(np.argmax(np.linalg.norm(moved, axis=1)))
    assert moved[peak, 2] < -0.08  # pushed back by 8 cm or more
    assert np.linalg.norm(moved[-1]) < 0.005  # and recovered
    speed = np.linalg.norm(np.diff(head, axis=0), axis=1) * 120
    assert speed.max() < 3.0  # as fast as a person, no pop
    legs = [skel.index(n) for n in skel.names if "Leg" in n or "Foot" in n or "Toe" in n]
    np.testing.assert_allclose(gpos[:, legs], gpos[:1, legs].repeat(len(times), 0), atol=1e-12)


def test_no_push_no_flinch() -> None:
    guard = library().clips["guard"].motion
    lrot = guard.lrot[0]
    out = react.flinch(guard.skeleton.names, lrot, np.array([0.0, 1.0, 0.0]), "head", 0.05)
    np.testing.assert_array_equal(out, lrot)
