"""Unit guessing from bone lengths and floor detection."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sparring.server.motion import bvh, characters, joint_map, kinematics, units
from sparring.server.motion.skeleton import Skeleton
from sparring.server.motion.units import UNITS, UnitsError

MOCAP = Path(__file__).resolve().parents[2].parent / "shared" / "mocap"
ALL_FILES = sorted(MOCAP.glob("*/*.bvh"))
CMU_3DSMAX = MOCAP / "cmu-3dsmax-friendly" / "131_01.bvh"


def master() -> Skeleton:
    return characters.library()["master"].skeleton


@pytest.mark.parametrize("path", ALL_FILES, ids=lambda p: p.name)
def test_every_file_gets_its_unit(path: Path) -> None:
    expected = UNITS["cmu"] if path == CMU_3DSMAX else UNITS["cm"]
    assert units.guess_scale_file(path) == expected
    # The same from the skeleton in file units and from the text.
    assert units.guess_scale(bvh.read(path).skeleton) == expected


def test_cmu_units_head_height() -> None:
    # README: the head joint of 131_01 is about 22.8 units above the floor.
    m = bvh.read(CMU_3DSMAX)
    jm = joint_map.detect(m.skeleton)
    p = kinematics.positions(m)
    head = np.median(p[:, jm["head"], 1]) - units.floor_m(p, jm)
    assert head == pytest.approx(22.8, abs=1.0)
    assert units.unit_name(units.guess_scale_file(CMU_3DSMAX)) == "cmu"


@pytest.mark.parametrize("name", ["m", "cm", "mm", "inch", "cmu"])
def test_our_humanoid_in_any_unit(name: str) -> None:
    in_file_units = master().scaled(1.0 / UNITS[name])
    assert units.guess_scale(in_file_units) == UNITS[name]


@pytest.mark.parametrize("name", ["m", "cm", "cmu"])
def test_unknown_rigs_fall_back_to_the_longest_bones(name: str) -> None:
    skel = master().scaled(1.0 / UNITS[name])
    renamed = Skeleton(tuple(f"j{i}" for i in range(skel.n_joints)), skel.parents, skel.offsets_m)
    with pytest.raises(joint_map.JointMapError):
        joint_map.detect(renamed)
    assert units.guess_scale(renamed) == UNITS[name]


def test_inhuman_sizes_are_refused() -> None:
    with pytest.raises(UnitsError, match="human-sized"):
        units.guess_scale(master().scaled(1e5))
    flat = Skeleton(("a", "b"), np.array([-1, 0]), np.zeros((2, 3)))
    with pytest.raises(UnitsError, match="no length"):
        units.guess_scale(flat)


def test_header_only_parse_with_crlf_and_many_frames() -> None:
    text = (
        "HIERARCHY\r\nROOT Hips\r\n{\r\n OFFSET 0 90 0\r\n"
        " CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\r\n"
        " JOINT Leg\r\n {\r\n  OFFSET 0 -45 0\r\n  CHANNELS 3 Zrotation Xrotation Yrotation\r\n"
        "  End Site\r\n  {\r\n   OFFSET 0 -45 0\r\n  }\r\n }\r\n}\r\n"
        "MOTION\r\nFrames: 2\r\nFrame Time: 0.01\r\n" + "0 90 0 0 0 0 0 0 0\r\n" * 2
    )
    skel = units.header_skeleton(text)
    assert skel.names == ("Hips", "Leg")
    assert skel.offsets_m[1].tolist() == [0.0, -45.0, 0.0]
    # Two bones of 45 and 0: mean of the longest is small, but cm still fits best.
    assert units.guess_scale(text) in (UNITS["cm"], UNITS["inch"])


def test_floor_is_the_lowest_foot_joint() -> None:
    skel = master()
    jm = joint_map.detect(skel)
    rest = kinematics.rest_positions(skel)
    poses = np.stack([rest, rest + np.array([0.0, 0.3, 0.0])])
    poses[1, jm["toe_tip_left"], 1] = -0.04  # one toe dips below the rest pose
    assert units.floor_m(poses, jm) == pytest.approx(-0.04)
    assert units.floor_m(rest, jm) == pytest.approx(0.025)  # toe joints stand 2.5 cm up
    assert units.grounded(poses, jm)[..., units.foot_indices(jm), 1].min() == pytest.approx(0.0)
    assert poses[1, jm["toe_tip_left"], 1] == -0.04  # grounded copies


@pytest.mark.parametrize("path", sorted((MOCAP / "accad-male2").glob("*.bvh")), ids=str)
def test_accad_floor_is_near_zero(path: Path) -> None:
    # README: the lowest foot joint of every ACCAD take is within about 2.5 cm of y = 0.
    m = bvh.read(path, scale=0.01)
    p = kinematics.positions(m)
    assert abs(units.floor_m(p, joint_map.detect(m.skeleton))) <= 0.026
