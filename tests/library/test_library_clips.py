"""The built-in clips: the physical and stylistic promises the annotations make."""

from __future__ import annotations

from functools import cache
from itertools import pairwise

import numpy as np
import pytest
from numpy.typing import NDArray

from sparring.server.library import catalog
from sparring.server.library.authoring import build, measure
from sparring.server.motion import kinematics, quat
from sparring.server.motion.motion import Motion

Array = NDArray[np.float64]
CLIPS = {c.name: c for c in catalog.load_catalog()}
STRIKES = sorted(n for n, c in CLIPS.items() if c.type in ("kick", "punch"))
TORSO = ("Hips", "Spine", "Spine1", "Spine2", "Neck")
MAX_SPEED_M_S = 15.0  # issue 11: no joint faster than a person can move it
CAPSULE_RADIUS_M = 0.1
TIME_TO_CONTACT_S = {"punch": (0.15, 0.3), "kick": (0.35, 0.6)}
DURATION_S = {"punch": (0.6, 1.0), "kick": (0.9, 1.6)}


@cache
def clip(name: str) -> tuple[Motion, Array]:
    m = catalog.load_motion(name)
    return m, kinematics.positions(m)


def test_the_paper_split_sixteen_strikes_plus_guard_and_four_steps():
    assert len(STRIKES) == 16
    for kind in ("kick", "punch"):
        for side in ("left", "right"):
            levels = sorted(CLIPS[n].level or "" for n in STRIKES if n.startswith(f"{kind}-")
                            and CLIPS[n].side == side)
            assert levels == ["free", "high", "low", "middle"]
    steps = {f"step-{d}" for d in ("forward", "back", "left", "right")}
    assert CLIPS["guard"].loop and steps <= set(CLIPS)


def test_regenerating_gives_the_committed_files(tmp_path):
    build.build_library(tmp_path)
    lib = build.library_dir()
    assert (tmp_path / "annotations.json").read_bytes() == (lib / "annotations.json").read_bytes()
    for name in CLIPS:
        committed = (lib / "clips" / f"{name}.bvh").read_bytes()
        assert (tmp_path / "clips" / f"{name}.bvh").read_bytes() == committed, name


@pytest.mark.parametrize("name", sorted(CLIPS))
def test_frames_and_timing_match_the_annotation(name):
    m, _ = clip(name)
    info = CLIPS[name]
    assert m.n_frames == info.frames and m.frame_time_s == pytest.approx(1 / 30)
    assert info.actor == "library-actor" and info.actor_height_m == 1.75


@pytest.mark.parametrize("name", sorted(CLIPS))
def test_nothing_goes_through_the_floor_or_moves_too_fast(name):
    m, p = clip(name)
    assert p[..., 1].min() > -0.005
    speed = np.linalg.norm(np.diff(p, axis=0), axis=-1) / m.frame_time_s
    assert speed.max() < MAX_SPEED_M_S


@pytest.mark.parametrize("name", STRIKES)
def test_support_foot_stays_planted(name):
    m, p = clip(name)
    info = CLIPS[name]
    assert info.support_frames == (0, m.n_frames - 1)
    foot = p[:, m.skeleton.index(info.support_joint or "")]
    assert np.linalg.norm((foot - foot[0])[:, [0, 2]], axis=1).max() < 0.01
    assert np.abs(foot[:, 1] - foot[0, 1]).max() < 0.005


@pytest.mark.parametrize("name", STRIKES)
def test_contact_frame_is_the_full_extension(name):
    m, p = clip(name)
    info = CLIPS[name]
    ext = measure.extension_m(m, info.strike_joint or "", p)
    f = info.contact_frame
    # From the guard to contact as the captures time it (accad-male2, strike point above
    # 1 m/s to contact): straight punches 0.17-0.23 s, kicks 0.3-0.47 s.
    lo, hi = TIME_TO_CONTACT_S[info.type]
    assert f is not None and lo <= f * m.frame_time_s <= hi
    assert ext[f] - ext[0] >= (0.35 if info.type == "kick" else 0.25)
    assert abs(int(np.argmax(ext)) - f) <= 1
    assert DURATION_S[info.type][0] <= m.duration_s <= DURATION_S[info.type][1]


def _angles_to(m: Motion, frame: int, pose: Array) -> Array:
    return quat.angle(quat.mul(quat.inv(pose), m.lrot[frame]))


@pytest.mark.parametrize("name", [*STRIKES, "step-forward", "step-back", "step-left", "step-right"])
def test_starts_and_ends_in_the_guard(name):
    guard, _ = clip("guard")
    m, _ = clip(name)
    for frame in (0, m.n_frames - 1):
        assert _angles_to(m, frame, guard.lrot[0]).max() < 1e-3
    np.testing.assert_allclose(m.root_pos_m[0], guard.root_pos_m[0], atol=1e-6)


def test_guard_loops():
    g, _ = clip("guard")
    assert _angles_to(g, g.n_frames - 1, g.lrot[0]).max() < 1e-6
    np.testing.assert_allclose(g.root_pos_m[-1], g.root_pos_m[0], atol=1e-9)


@pytest.mark.parametrize("direction", ["forward", "back", "left", "right"])
def test_steps_displace_the_root_and_lift_the_moving_feet(direction):
    m, p = clip(f"step-{direction}")
    info = CLIPS[f"step-{direction}"]
    axis, sign = {"forward": (2, 1), "back": (2, -1), "left": (0, 1), "right": (0, -1)}[direction]
    moved = p[-1, 0] - p[0, 0]
    assert moved[axis] == pytest.approx(sign * (info.step_m or 0), abs=1e-6)
    for toe in ("LeftToeBase", "RightToeBase"):
        q = p[:, m.skeleton.index(toe)]
        on_floor = q[1:, 1] < q[0, 1] + 0.002
        slide = np.linalg.norm(np.diff(q, axis=0)[:, [0, 2]], axis=1)
        assert slide[on_floor].max() < 0.004  # no gliding: a foot moves only when lifted
        assert np.linalg.norm(q[-1] - q[0]) == pytest.approx(0.3, abs=1e-6)


def _mirror_delta(v: Array) -> Array:
    return v * np.array([-1.0, 1.0, 1.0])


@pytest.mark.parametrize("name", [n for n in STRIKES if n.endswith("-right")])
def test_left_clips_mirror_right_clips_about_the_guard(name):
    right, pr = clip(name)
    left, pl = clip(name.replace("-right", "-left"))
    assert left.n_frames == right.n_frames
    assert CLIPS[name].contact_frame == CLIPS[name.replace("-right", "-left")].contact_frame
    sk = right.skeleton
    # the pelvis path and (for punches) the striking fist's path, departures from the guard
    np.testing.assert_allclose(pl[:, 0] - pl[0, 0], _mirror_delta(pr[:, 0] - pr[0, 0]), atol=1e-6)
    if name.startswith("punch"):
        fr, fl = sk.index("RightFist"), sk.index("LeftFist")
        np.testing.assert_allclose(pl[:, fl] - pl[0, fl], _mirror_delta(pr[:, fr] - pr[0, fr]),
                                   atol=1e-5)
    # the spine's local rotations: departures from the guard, mirrored (x, -y, -z, w)
    for j in (sk.index(n) for n in ("Spine", "Spine1", "Spine2", "Neck", "Head")):
        dr = quat.mul(quat.inv(right.lrot[0, j]), right.lrot[:, j]) * [1, -1, -1, 1]
        dl = quat.mul(quat.inv(left.lrot[0, j]), left.lrot[:, j])
        assert quat.angle(quat.mul(quat.inv(dr), dl)).max() < 1e-6


@pytest.mark.parametrize("name", [n for n in STRIKES if n.startswith("kick") and
                                  CLIPS[n].level in ("high", "middle")])
def test_kicks_are_chambered(name):
    m, p = clip(name)
    side = "Right" if CLIPS[name].side == "right" else "Left"
    knee, hip = m.skeleton.index(side + "Leg"), m.skeleton.index(side + "UpLeg")
    f = CLIPS[name].contact_frame or 0
    chambered = np.flatnonzero(p[:f, knee, 1] > p[:f, hip, 1])
    assert len(chambered) > 0
    toe = p[:, m.skeleton.index(side + "ToeTip")]
    # the knee is up before the foot is out: at the first chambered frame the foot is
    # still well short of its contact extension
    ext = measure.extension_m(m, side + "ToeTip", p)
    assert ext[chambered[0]] < ext[f] - 0.2 and toe[f, 1] > 0.9


def _segment_distance(p: Array, a: Array, b: Array) -> Array:
    ab = b - a
    s = np.clip(np.sum((p - a) * ab, -1) / np.maximum(np.sum(ab * ab, -1), 1e-12), 0.0, 1.0)
    return np.linalg.norm(p - (a + s[..., None] * ab), axis=-1)


@pytest.mark.parametrize("name", [*STRIKES, "guard"])
def test_fists_stay_out_of_the_torso(name):
    m, p = clip(name)
    torso = [m.skeleton.index(n) for n in TORSO]
    for fist in ("LeftFist", "RightFist"):
        f = p[:, m.skeleton.index(fist)]
        d = np.min([_segment_distance(f, p[:, a], p[:, b]) for a, b in pairwise(torso)], 0)
        assert d.min() > CAPSULE_RADIUS_M, (fist, int(np.argmin(d)), float(d.min()))
