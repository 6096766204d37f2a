"""Mirroring a motion across the fighter's sagittal plane, on every real capture convention."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from sparring.server.motion import bvh, kinematics, mirror, quat, units
from sparring.server.motion.motion import Motion
from sparring.server.motion.skeleton import Skeleton
from tests.conftest import MOCAP

#: One file per skeleton convention of the shared captures.
FILES = {
    "accad": "accad-male2/Male2_G9_RoundhouseRight.bvh",
    "bandai": "bandai-namco-1/dataset-1_kick_normal_001.bvh",  # 6 channels on every joint
    "cmu-3dsmax": "cmu-3dsmax-friendly/131_01.bvh",
    "cmu-daz": "cmu-daz-friendly/01_01.bvh",
    "iclone": "cmu-iclone-cc/002_01.bvh",  # 101 joints: twists, fingers, toes, eyes
}
PLANE = mirror.Plane(facing_rad=0.7, centre_xz=(0.3, -0.2))


@cache
def _motion(key: str) -> Motion:
    path = MOCAP / FILES[key]
    return bvh.read(path, scale=units.guess_scale_file(path))


def _in_fighter_frame(points_m: np.ndarray, plane: mirror.Plane) -> np.ndarray:
    """World points in the frame whose +Z is the facing and whose origin is the centre."""
    centre = np.array([plane.centre_xz[0], 0.0, plane.centre_xz[1]])
    return quat.apply(quat.yaw_rotation(np.float64(-plane.facing_rad)), points_m - centre)


@pytest.mark.parametrize("key", sorted(FILES))
def test_mirroring_twice_is_the_identity(key: str) -> None:
    m = _motion(key)
    back = mirror.mirror(mirror.mirror(m, PLANE), PLANE)
    np.testing.assert_allclose(back.lrot, m.lrot, atol=1e-9)
    np.testing.assert_allclose(back.lpos_m, m.lpos_m, atol=1e-9)
    np.testing.assert_allclose(back.skeleton.offsets_m, m.skeleton.offsets_m, atol=1e-12)


@pytest.mark.parametrize("key", sorted(FILES))
def test_positions_are_reflected_with_the_sides_swapped(key: str) -> None:
    m = _motion(key)
    sigma = mirror.side_permutation(m.skeleton)
    before = _in_fighter_frame(kinematics.positions(m), PLANE)
    after = _in_fighter_frame(kinematics.positions(mirror.mirror(m, PLANE)), PLANE)
    np.testing.assert_allclose(after, before[:, sigma] * np.array([-1.0, 1.0, 1.0]), atol=1e-9)


@pytest.mark.parametrize("key", sorted(FILES))
def test_every_sided_joint_trades_places_with_its_named_partner(key: str) -> None:
    skel = _motion(key).skeleton
    partners = mirror.partner_names(skel)
    for name, other in partners.items():
        assert partners[other] == name
        if name in ("lhand", "rhand"):  # CMU 3dsMax: paired by place (under the wrists)
            assert other == {"lhand": "rhand", "rhand": "lhand"}[name]
        elif name != skel.names[0]:
            assert other == mirror.swap_side_name(name) or other == name, (name, other)
    assert sum(a != b for a, b in partners.items()) >= 16  # both arms and legs at least


def test_a_mirrored_right_kick_kicks_with_the_left_foot() -> None:
    m = _motion("accad")  # Male2_G9_RoundhouseRight
    i = m.skeleton.index
    plane = mirror.Plane(0.0, (0.0, 0.0))
    mm = mirror.mirror(m, plane)
    right_top = kinematics.positions(m)[:, i("RightToeBase"), 1].max()
    left_top = kinematics.positions(mm)[:, i("LeftToeBase"), 1].max()
    assert left_top == pytest.approx(right_top, abs=1e-9) and left_top > 1.0


@pytest.mark.parametrize(
    ("name", "other"),
    [
        ("LeftUpLeg", "RightUpLeg"), ("Hand_R", "Hand_L"), ("CC_Base_L_Thigh", "CC_Base_R_Thigh"),
        ("LHipJoint", "RHipJoint"), ("lThigh", "rThigh"), ("leftEye", "rightEye"),
        ("rot:LeftArm", "rot:RightArm"), ("Hips", "Hips"), ("Spine1", "Spine1"),
    ],
)  # fmt: skip
def test_side_names(name: str, other: str) -> None:
    assert mirror.swap_side_name(name) == other and mirror.swap_side_name(other) == name


def test_a_lopsided_skeleton_is_a_mirror_error() -> None:
    m = _motion("accad")
    skel = m.skeleton
    extra = skel.names.index("LeftHand")
    lopsided = Skeleton(
        (*skel.names, "LeftThumb"),
        np.append(skel.parents, extra),
        np.vstack([skel.offsets_m, [0.02, 0.0, 0.0]]),
        (*skel.channels, ("Zrotation", "Xrotation", "Yrotation")),
    )
    with pytest.raises(mirror.MirrorError, match="LeftHand and RightHand"):
        mirror.side_permutation(lopsided)


def test_the_plane_must_be_finite() -> None:
    with pytest.raises(ValueError, match="finite"):
        mirror.Plane(float("nan"), (0.0, 0.0))
