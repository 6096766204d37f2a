"""Every shared real capture reads, and survives read -> write -> read."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sparring.server.motion import bvh, bvh_write, kinematics
from tests.conftest import MOCAP

FILES = sorted(MOCAP.glob("*/*.bvh"))


def test_the_shared_captures_are_there() -> None:
    assert len(FILES) == 51  # as ../shared/mocap/README.md counts them
    assert {p.parent.name for p in FILES} == {
        "accad-male2",
        "accad-male2-more",
        "bandai-namco-1",
        "cmu-daz-friendly",
        "cmu-3dsmax-friendly",
        "cmu-iclone-cc",
    }


@pytest.mark.parametrize("path", FILES, ids=[p.name for p in FILES])
def test_round_trip_keeps_joint_positions(path: Path) -> None:
    m = bvh.read(path, scale=0.01)
    again = bvh.parse(bvh_write.dumps(m), source=f"rewritten {path.name}")
    assert again.skeleton.names == m.skeleton.names
    assert again.n_frames == m.n_frames
    p, q = kinematics.positions(m), kinematics.positions(again)
    assert np.max(np.abs(p - q)) <= 1e-6 * np.max(np.abs(p))


def test_accad_skeleton_and_units() -> None:
    m = bvh.read(MOCAP / "accad-male2" / "Male2_G2_FrontKick.bvh", scale=0.01)
    assert m.skeleton.n_joints == 22 and m.skeleton.names[0] == "Hips"
    assert m.n_frames == 70 and abs(m.frame_time_s - 1 / 30) < 1e-6
    pos = kinematics.positions(m)
    # cm -> m once at load: hips about 0.9 m up, feet on the floor.
    assert 0.8 < np.median(pos[:, 0, 1]) < 1.0
    feet = [m.skeleton.index(n) for n in ("LeftToeBase", "RightToeBase")]
    assert abs(pos[:, feet, 1].min()) < 0.03


def test_bandai_six_channels_everywhere_and_cmu_mixed_orders() -> None:
    b = bvh.read(MOCAP / "bandai-namco-1" / "dataset-1_walk_normal_001.bvh", scale=0.01)
    assert all(len(c) == 6 for c in b.skeleton.channels)
    cmu = bvh.read(MOCAP / "cmu-3dsmax-friendly" / "131_01.bvh", scale=0.056444)
    orders = {cmu.skeleton.rotation_order(j) for j in range(cmu.skeleton.n_joints)}
    assert {"ZXY", "ZYX"} <= orders
    head = cmu.skeleton.index("Head")
    assert 1.1 < np.median(kinematics.positions(cmu)[:, head, 1]) < 1.5
