"""Joint maps: the data files, detection on every real convention, and derived measures."""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from sparring.server.motion import bvh, characters, joint_map, kinematics, units
from sparring.server.motion.joint_map import ROLES, JointMapError
from sparring.server.motion.motion import Motion
from sparring.server.motion.skeleton import Skeleton

MOCAP = Path(__file__).resolve().parents[2].parent / "shared" / "mocap"

CONVENTION_OF = {
    "accad-male2": "accad",
    "accad-male2-more": "accad",
    "bandai-namco-1": "bandai",
    "cmu-daz-friendly": "cmu-daz",
    "cmu-3dsmax-friendly": "cmu-3dsmax",
    "cmu-iclone-cc": "iclone-cc",
}
ALL_FILES = sorted(MOCAP.glob("*/*.bvh"))


@cache
def read(path: Path) -> Motion:
    return bvh.read(path, scale=units.guess_scale_file(path))


def master() -> Skeleton:
    return characters.library()["master"].skeleton


def test_the_mocap_folder_is_there() -> None:
    # Every folder of the shared captures has a known convention (a new folder must be added).
    assert ALL_FILES
    assert {p.parent.name for p in ALL_FILES} == set(CONVENTION_OF)


def test_builtin_maps_cover_every_role_of_six_conventions() -> None:
    maps = joint_map.load_maps()
    assert set(maps) == {"sparring", "accad", "bandai", "cmu-daz", "cmu-3dsmax", "iclone-cc"}
    for m in maps.values():
        assert set(m.roles) == set(ROLES)


@pytest.mark.parametrize("path", ALL_FILES, ids=lambda p: p.name)
def test_detect_finds_the_convention_of_every_file(path: Path) -> None:
    jm = joint_map.detect(read(path).skeleton)
    assert jm.convention == CONVENTION_OF[path.parent.name]


def test_detect_finds_our_humanoid() -> None:
    jm = joint_map.detect(master())
    assert jm.convention == "sparring"
    assert jm.strike_joint("punch", "left") == "LeftFist"
    assert jm.strike_joint("kick", "right") == "RightToeTip"


def test_index_helpers_return_index_arrays() -> None:
    skel = master()
    jm = joint_map.detect(skel)
    assert jm["hips"] == 0
    assert jm.indices(["head", "hips"]).tolist() == [skel.index("Head"), 0]
    assert jm.sided("fist").tolist() == [skel.index("LeftFist"), skel.index("RightFist")]
    names = [skel.names[i] for i in jm.limb("leg", "right")]
    assert names == ["RightUpLeg", "RightLeg", "RightFoot", "RightToeTip"]
    with pytest.raises(KeyError, match="not a role"):
        jm["nose"]


def test_detect_names_the_missing_joints() -> None:
    skel = master()
    names = tuple("Pelvis" if n == "Hips" else n for n in skel.names)
    renamed = Skeleton(names, skel.parents, skel.offsets_m)
    with pytest.raises(JointMapError, match="sparring lacks \\['Hips'\\]"):
        joint_map.detect(renamed)


def test_a_bad_map_file_is_named(tmp_path: Path) -> None:
    doc = {"convention": "x", "roles": {"hips": "Hips"}}
    (tmp_path / "x.json").write_text(json.dumps(doc), encoding="utf-8")
    with pytest.raises(JointMapError, match=r"x\.json.*roles missing"):
        joint_map.load_maps(tmp_path)
    (tmp_path / "x.json").write_text("{", encoding="utf-8")
    with pytest.raises(JointMapError, match=r"x\.json: JSONDecodeError"):
        joint_map.load_maps(tmp_path)


@pytest.mark.parametrize(
    "path", [p for p in ALL_FILES if p.parent.name != "cmu-daz-friendly"], ids=lambda p: p.name
)
def test_left_joints_are_on_the_fighters_left(path: Path) -> None:
    # Forward from the feet (ankle -> toe), not from the names: +X left = up x forward.
    m = read(path)
    jm = joint_map.detect(m.skeleton)
    p = kinematics.positions(m)
    fwd = (p[:, jm.sided("toe")] - p[:, jm.sided("ankle")]).sum(axis=1)
    left = np.cross([0.0, 1.0, 0.0], fwd)
    hip_line = p[:, jm["hip_left"]] - p[:, jm["hip_right"]]
    assert np.median(np.sum(hip_line * left, axis=-1)) > 0.0


def test_lengths_of_our_humanoid_are_its_segments() -> None:
    skel = master()
    jm = joint_map.detect(skel)
    assert joint_map.leg_length_m(skel, jm) == pytest.approx(0.43 + 0.42)
    assert joint_map.arm_length_m(skel, jm) == pytest.approx(0.28 + 0.25)
    rest = kinematics.rest_positions(skel)
    # The same bones measured on a pose give the same lengths.
    assert joint_map.leg_length_m(skel, jm, rest[None]) == pytest.approx(0.85)


def test_height_estimates_of_our_humanoid_are_near_its_height() -> None:
    skel = master()
    jm = joint_map.detect(skel)
    rest = kinematics.rest_positions(skel)
    assert joint_map.height_from_leg_m(skel, jm) == pytest.approx(0.85 / 0.49)
    floor = units.floor_m(rest, jm)
    assert joint_map.height_from_pose_m(skel, jm, rest, floor) == pytest.approx(1.75, abs=0.03)
    assert joint_map.standing_height_m(skel, jm, rest, floor) == pytest.approx(1.75, abs=0.03)
    with pytest.raises(ValueError, match="floor_m"):
        joint_map.standing_height_m(skel, jm, rest)


ACTOR_FILES = sorted((MOCAP / "accad-male2").glob("*.bvh")) + sorted(
    (MOCAP / "bandai-namco-1").glob("*.bvh")
)


@pytest.mark.parametrize("path", ACTOR_FILES, ids=lambda p: p.name)
def test_actor_heights_are_plausible(path: Path) -> None:
    m = read(path)
    jm = joint_map.detect(m.skeleton)
    p = kinematics.positions(m)
    height = joint_map.standing_height_m(m.skeleton, jm, p, units.floor_m(p, jm))
    expected = 1.76 if path.parent.name == "accad-male2" else 1.58
    assert 1.5 <= height <= 1.95
    assert height == pytest.approx(expected, abs=0.04)  # one actor per folder
