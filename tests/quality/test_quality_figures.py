"""Motion-quality figures on tiny hand-checkable BVH goldens, invariants, and real captures."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sparring.server.motion import bvh, quat
from sparring.server.motion.motion import Motion
from sparring.server.quality import contacts, figures, hinges
from sparring.server.quality.roles import Roles
from tests.conftest import MOCAP

#: A leg: pelvis 1 m up, knee, ankle 10 cm up, ball of the foot 2.5 cm up (the rest stands).
LEG = """HIERARCHY
ROOT Hips
{
  OFFSET 0 1 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Knee
  {
    OFFSET 0 -0.45 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Ankle
    {
      OFFSET 0 -0.45 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT Toe
      {
        OFFSET 0 -0.075 0.1
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 0 0.05
        }
      }
    }
  }
}
"""
ROLES = Roles(pelvis=0, feet=np.array([[2, 3]]), hinges=np.array([[0, 1, 2]]),
              hinge_names=("knee",), legs=np.array([[0, 1, 2]]))  # fmt: skip
DT = 1.0 / 30.0


def leg_bvh(root: np.ndarray, knee_x_deg: np.ndarray | None = None, dt: float = DT) -> str:
    """The leg's BVH text: ``root`` ``(F, 3)`` positions, the knee bent about X."""
    n = len(root)
    knee = np.zeros(n) if knee_x_deg is None else knee_x_deg
    rows = [[*r, 0, 0, 0, 0, k, 0, 0, 0, 0, 0, 0, 0] for r, k in zip(root, knee, strict=True)]
    body = "\n".join(" ".join(f"{v:.9g}" for v in row) for row in rows)
    return f"{LEG}MOTION\nFrames: {n}\nFrame Time: {dt:.9g}\n{body}\n"


def measure(text: str) -> figures.Quality:
    return figures.measure_motion(bvh.parse(text), ROLES)


def standing_root(n: int) -> np.ndarray:
    return np.tile([0.0, 1.0, 0.0], (n, 1))


def test_a_foot_sliding_five_centimetres_while_planted_skates_five_centimetres() -> None:
    root = standing_root(21)
    root[:11, 0] = np.linspace(0.0, 0.05, 11)  # 0.5 cm a frame: 0.15 m/s, still "slow"
    root[11:, 0] = 0.05
    root[11:16, 1] = 1.1  # lifted 10 cm: no contact
    q = measure(leg_bvh(root))
    assert q.skating_m == pytest.approx((0.05,), abs=1e-9)
    assert q.contacts == (2,)  # the slide, then standing still where it ended
    assert q.standing_pelvis_m == pytest.approx(1.0)
    assert q.pelvis_ratio == pytest.approx(1.0)


def test_each_contact_keeps_its_own_skating() -> None:
    """Two points at 30 Hz: the first stands, is lifted, then slides 2 cm; the second stands
    all along. Three contacts, travelling 0, 2 and 0 cm (the p99 figure's input)."""
    pts = np.zeros((30, 2, 3))
    pts[10:15, 0, 1] = 0.1
    pts[15:, 0, 0] = np.linspace(0.0, 0.02, 15)
    c = contacts.detect(pts[:, :, None], np.zeros((2, 1)), 1 / 30)  # each point a foot
    assert c.count.tolist() == [2, 1]
    np.testing.assert_allclose(np.sort(c.per_contact_m), [0.0, 0.0, 0.02], atol=1e-12)


def test_a_foot_pivoting_on_its_ball_does_not_skate_and_one_sliding_does() -> None:
    """A foot of two points (heel, ball) at 30 Hz, both low: turning 40 degrees about its
    ball, the heel swings 9 cm slowly and the ball stays (0 cm); sliding 3 cm, both travel
    (3 cm). Point by point, the pivot's heel would count 9 cm."""
    f = 30
    yaw = np.linspace(0.0, np.deg2rad(40.0), f)
    heel = np.stack([-0.13 * np.sin(yaw), np.zeros(f), -0.13 * np.cos(yaw)], axis=-1)
    pivot = np.stack([heel, np.zeros((f, 3))], axis=1)[:, None]  # (F, 1 foot, 2 points, 3)
    slide = np.stack([[0.0, 0.0, -0.13], [0.0, 0.0, 0.0]])[None, None] + np.linspace(
        0.0, 0.03, f)[:, None, None, None] * [1.0, 0.0, 0.0]  # fmt: skip
    both = np.concatenate([pivot, slide], axis=1)
    c = contacts.detect(both, np.zeros((2, 2)), 1 / 30)
    np.testing.assert_allclose(c.skating_m, [0.0, 0.03], atol=1e-12)
    assert c.count.tolist() == [1, 1] and c.in_contact.all()
    per_point = contacts.detect(both.reshape(f, 4, 1, 3), np.zeros((4, 1)), 1 / 30)
    assert per_point.skating_m[0] == pytest.approx(0.13 * np.deg2rad(40.0), rel=1e-3)


def test_a_foot_landing_heel_first_does_not_skate_but_a_slide_on_its_ball_does() -> None:
    """One foot (heel, ball) at 30 Hz. Landing: the heel stands from the first frame while
    the ball, still in the air, comes down and 1.5 cm forward; then the foot turns on its
    ball, the heel swinging 2 cm: 0 cm (over the whole run, the stiller point, the ball,
    went 1.5 cm). Sliding: the ball stands and slides 3 cm while the heel touches for one
    frame only: 3 cm."""
    f = 20
    land = np.zeros((f, 1, 2, 3))
    land[:, 0, 1] = [0.0, 0.0, 0.13]
    land[:5, 0, 1, 1] = np.linspace(0.06, 0.0, 5)  # the ball comes down over 5 frames...
    land[:5, 0, 1, 2] += np.linspace(-0.015, 0.0, 5)  # ... moving 1.5 cm forward, slowly
    land[5:, 0, 0, 0] = np.linspace(0.0, 0.02, f - 5)  # then the heel swings round it
    c = contacts.detect(land, np.zeros((1, 2)), 1 / 30)
    assert c.count.tolist() == [1] and c.skating_m[0] == pytest.approx(0.0, abs=1e-12)
    slide = np.zeros((f, 1, 2, 3))
    slide[:, 0, 1] = [0.0, 0.0, 0.13]
    slide[:, 0, :, 0] += np.linspace(0.0, 0.03, f)[:, None]  # both points slide 3 cm ...
    slide[1:, 0, 0, 1] = 0.1  # ... the heel up after the first frame
    c = contacts.detect(slide, np.zeros((1, 2)), 1 / 30)
    assert c.skating_m[0] == pytest.approx(0.03, abs=1e-9)


def test_a_fast_glide_is_a_step_not_a_contact() -> None:
    root = standing_root(11)
    root[:, 0] = np.linspace(0.0, 0.2, 11)  # 2 cm a frame: 0.6 m/s
    assert measure(leg_bvh(root)).skating_m == (0.0,)


def test_a_knee_bending_the_other_way_in_one_frame_is_a_flip() -> None:
    knee = np.array([40.0] * 6 + [-40.0] * 4)
    q = measure(leg_bvh(standing_root(10), knee))
    assert q.flips == {"knee": 1}


def test_a_knee_straightening_and_bending_back_is_no_flip() -> None:
    # through 5 degrees (nearly straight) between the two bends: the noise zone
    knee = np.array([40.0] * 5 + [5.0] + [-40.0] * 4)
    assert measure(leg_bvh(standing_root(10), knee)).flips == {}


def test_a_hinge_folded_flat_flipping_over_is_not_counted() -> None:
    # past 150 degrees the segments are nearly parallel: the bend plane is noise again
    knee = np.array([160.0] * 6 + [-160.0] * 4)
    assert measure(leg_bvh(standing_root(10), knee)).flips == {}


def test_a_knee_swinging_round_its_limb_line_in_one_frame_is_a_flip() -> None:
    gpos = np.zeros((2, 4, 3))
    gpos[:, 0] = (0.0, 1.0, 0.0)
    gpos[:, 2] = (0.0, 0.2, 0.0)
    gpos[0, 1] = (0.0, 0.6, 0.2)  # knee forward
    gpos[1, 1] = (0.2, 0.6, -0.02)  # knee out to the side and back: swung 90+ degrees
    grot = quat.identity((2, 4))
    assert hinges.flips(gpos, grot, ROLES.hinges).tolist() == [[True]]
    assert np.rad2deg(hinges.swing_rad(gpos, ROLES.hinges)[0, 0]) > 90.0


def _bent_plane(angles_deg: np.ndarray) -> np.ndarray:
    """A 30-degree knee whose bend plane turns about the vertical limb line, frame by frame."""
    a = np.deg2rad(angles_deg)
    gpos = np.zeros((len(a), 4, 3))
    gpos[:, 0] = (0.0, 1.0, 0.0)
    gpos[:, 2] = (0.0, 0.2, 0.0)
    gpos[:, 1] = np.stack([0.107 * np.sin(a), np.full_like(a, 0.6), 0.107 * np.cos(a)], -1)
    return gpos


def test_a_bend_plane_turning_slowly_round_is_no_flip() -> None:
    """The knee stands still, then turns 10 degrees a frame through 130: it never bends
    the other way within a frame (the old rule, the side against the clip's mean normal,
    saw a flip where it crossed that mean's perpendicular, 10 degrees in one frame)."""
    gpos = _bent_plane(np.concatenate((np.zeros(15), np.arange(10.0, 131.0, 10.0))))
    assert not hinges.flips(gpos, quat.identity((len(gpos), 4)), ROLES.hinges).any()


def test_a_thigh_twisting_round_under_a_still_knee_is_a_flip() -> None:
    """The knee stays put but the thigh's own frame turns 180 degrees about it in one
    frame: the hinge axis reverses (a skinned thigh would wring), with no swing at all."""
    gpos = _bent_plane(np.zeros(2))
    grot = quat.identity((2, 4))
    grot[1, 0] = quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), np.pi)
    assert hinges.swing_rad(gpos, ROLES.hinges)[0, 0] < 1e-9
    assert hinges.flips(gpos, grot, ROLES.hinges).tolist() == [[True]]


def test_a_pelvis_sinking_to_half_height_has_ratio_one_half() -> None:
    root = standing_root(10)
    root[:, 1] = np.linspace(1.0, 0.5, 10)
    q = measure(leg_bvh(root))
    assert q.lowest_pelvis_m == pytest.approx(0.5)
    assert q.pelvis_ratio == pytest.approx(0.5)


def test_the_lowest_joint_under_the_floor_is_named_with_its_frame() -> None:
    root = standing_root(6)
    root[4, 1] = 0.95  # the ball of the foot 2.5 cm under the floor at frame 4
    q = measure(leg_bvh(root))
    assert (q.lowest_joint, q.lowest_frame) == ("Toe", 4)
    assert q.lowest_joint_m == pytest.approx(-0.025)


def test_a_body_moving_at_two_metres_a_second_peaks_at_two() -> None:
    root = standing_root(9)
    root[:, 2] = 2.0 * DT * np.arange(9)
    q = measure(leg_bvh(root))
    assert q.peak_joint_speed_m_s == pytest.approx(2.0)
    assert q.root_speed_m_s == pytest.approx(2.0)
    assert q.pelvis_travel_legs == pytest.approx(2.0 * DT * 8 / 0.9)


def test_a_stretched_bone_shows_its_change() -> None:
    text = leg_bvh(standing_root(3))
    m = bvh.parse(text)
    lpos = m.lpos_m.copy()
    lpos[1, 2] = (0.0, -0.46, 0.0)  # the shin 1 cm longer in frame 1
    q = figures.measure_motion(Motion(m.skeleton, m.lrot, lpos, DT), ROLES)
    assert q.bone_change_m == pytest.approx(0.01)
    assert measure(text).bone_change_m < 1e-12


def _slide(direction: float, length: float) -> Motion:
    n = 16
    root = standing_root(n)
    step = np.linspace(0.0, length, n)
    root[:, 0], root[:, 2] = step * np.cos(direction), step * np.sin(direction)
    return bvh.parse(leg_bvh(root))


def _moved(m: Motion, yaw: float, shift: np.ndarray) -> Motion:
    q = quat.yaw_rotation(np.float64(yaw))
    lrot, lpos = m.lrot.copy(), m.lpos_m.copy()
    lrot[:, 0] = quat.mul(q, lrot[:, 0])
    lpos[:, 0] = quat.apply(q, lpos[:, 0]) + shift
    return Motion(m.skeleton, lrot, lpos, m.frame_time_s)


@settings(max_examples=40, deadline=None)
@given(
    st.floats(0.0, 2 * np.pi), st.floats(0.0, 0.12), st.floats(-np.pi, np.pi),
    st.floats(-3.0, 3.0), st.floats(-3.0, 3.0),
)  # fmt: skip
def test_skating_does_not_depend_on_where_the_fighter_stands_or_faces(
    direction: float, length: float, yaw: float, x: float, z: float
) -> None:
    m = _slide(direction, length)
    a = figures.measure_motion(m, ROLES)
    b = figures.measure_motion(_moved(m, yaw, np.array([x, 0.0, z])), ROLES)
    assert b.skating_m == pytest.approx(a.skating_m, abs=1e-9)
    assert b.contacts == a.contacts
    assert b.peak_joint_speed_m_s == pytest.approx(a.peak_joint_speed_m_s, abs=1e-9)


@settings(max_examples=30, deadline=None)
@given(st.floats(0.0, 0.3), st.sampled_from([0.5, 2.0, 4.0]))
def test_speeds_scale_with_the_frame_rate(length: float, factor: float) -> None:
    m = _slide(0.3, length)
    a = figures.measure_motion(m, ROLES)
    faster = Motion(m.skeleton, m.lrot, m.lpos_m, m.frame_time_s / factor)
    b = figures.measure_motion(faster, ROLES)
    assert b.peak_joint_speed_m_s == pytest.approx(factor * a.peak_joint_speed_m_s)
    assert b.root_speed_m_s == pytest.approx(factor * a.root_speed_m_s)


ACCAD = sorted((MOCAP / "accad-male2").glob("*.bvh"))


@pytest.mark.parametrize("path", ACCAD, ids=lambda p: p.stem)
def test_real_captures_meet_the_body_targets_a_person_meets(path: object) -> None:
    # The source figures: a performer's body is the yardstick of issue 11's targets.
    q = figures.measure_motion(figures.read(str(path)))
    assert q.bone_change_m < 1e-9 and q.flips == {}
    assert 0.85 < q.pelvis_ratio < 1.06
    assert q.lowest_joint_m > -0.03
    assert q.peak_joint_speed_m_s < 15.0 and q.root_speed_m_s < 4.0


def test_the_quality_command_prints_json_per_file() -> None:
    files = [str(ACCAD[0]), str(MOCAP / "bandai-namco-1" / "dataset-1_kick_normal_001.bvh")]
    out = subprocess.run(
        [sys.executable, "-m", "sparring.server.cli", "quality", *files, "--json"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    doc = json.loads(out.stdout)
    assert sorted(doc) == sorted(files)
    assert doc[files[1]]["fastest_joint"] == "Toes_R"
    assert len(doc[files[0]]["skating_m"]) == 2
    assert -0.05 < doc[files[0]]["lowest_heel_m"] < 0.05  # a capture's heel near its floor


def test_the_quality_command_prints_a_line_per_file_with_the_heel() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "sparring.server.cli", "quality", str(ACCAD[0])],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert out.stdout.startswith(str(ACCAD[0]) + ": pelvis ") and " cm, heel " in out.stdout


def test_the_quality_command_names_a_bad_file_and_exits_2(tmp_path: object) -> None:
    bad = f"{tmp_path}/bad.bvh"
    with open(bad, "w") as f:
        f.write("HIERARCHY\nROOT Hips\n{\n")
    out = subprocess.run(
        [sys.executable, "-m", "sparring.server.cli", "quality", bad, "--scale", "1"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert out.returncode == 2 and "bad.bvh" in out.stderr


def test_pelvis_paths_compare_in_leg_lengths() -> None:
    src = np.zeros((4, 3))
    src[:, 2] = [0.0, 0.1, 0.2, 0.3]  # 0.3 m forward on 1 m legs
    out = src * 1.2 + [5.0, 0.0, 5.0]  # the same path on 1.2 m legs, elsewhere
    assert figures.path_distance_legs(out, 1.2, src, 1.0) == pytest.approx(0.0)
    pinned = np.tile(out[:1], (4, 1))  # the pipeline pulled the travel back
    assert figures.path_distance_legs(pinned, 1.2, src, 1.0) == pytest.approx(0.3)
