"""BVH reading and writing: tiny goldens worked out by hand, round trips, bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sparring.server.motion import bvh, bvh_write, kinematics

# A root and one child, in centimetres; positions below are worked out by hand.
LEG = """HIERARCHY
ROOT hips
{
  OFFSET 5 5 5
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT knee
  {
    OFFSET 0 -10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -10 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.5
1 100 0 0 0 0 0 0 0
1 100 0 90 0 0 0 0 90
"""


def test_golden_leg_positions_by_hand() -> None:
    m = bvh.parse(LEG, scale=0.01)
    assert m.skeleton.names == ("hips", "knee")
    assert m.frame_time_s == 0.5 and m.n_frames == 2
    grot, gpos = kinematics.forward(m.skeleton, m.lrot, m.lpos_m)
    # Position channels replace the root OFFSET (5 5 5 is ignored).
    np.testing.assert_allclose(gpos[0], [[0.01, 1.0, 0.0], [0.01, 0.9, 0.0]], atol=1e-12)
    # Frame 1: hips turn 90 deg about Z, so the thigh (0,-10,0) points along +X.
    np.testing.assert_allclose(gpos[1], [[0.01, 1.0, 0.0], [0.11, 1.0, 0.0]], atol=1e-12)
    # The knee's Y turn leaves the shin along the thigh: the end site is 10 cm further on +X.
    end = kinematics.end_site_positions(m.skeleton, grot, gpos)
    np.testing.assert_allclose(end[1], [[0.21, 1.0, 0.0]], atol=1e-12)


@pytest.mark.parametrize(
    ("channels", "expected_end"),
    [
        # R = Rz Rx Ry: Ry leaves -Y, Rx(90) takes -Y to -Z, Rz keeps -Z.
        ("Zrotation Xrotation Yrotation", [0.0, 1.0 - 0.1, -0.1]),
        # R = Rx Ry Rz: Rz(90) takes -Y to +X, Ry(0), Rx keeps +X.
        ("Xrotation Yrotation Zrotation", [0.1, 1.0 - 0.1, 0.0]),
    ],
)
def test_rotation_order_follows_channel_order(channels: str, expected_end: list[float]) -> None:
    text = LEG.replace("CHANNELS 3 Zrotation Xrotation Yrotation", f"CHANNELS 3 {channels}")
    # knee angles: Z = 90, X = 90 in whatever order the channels list them.
    order = channels.split()
    angles = {"Zrotation": 90, "Xrotation": 90, "Yrotation": 0}
    vals = " ".join(str(angles[c]) for c in order)
    text = text.replace("1 100 0 0 0 0 0 0 0\n1 100 0 90 0 0 0 0 90", f"0 100 0 0 0 0 {vals}")
    text = text.replace("Frames: 2", "Frames: 1")
    m = bvh.parse(text, scale=0.01)
    grot, gpos = kinematics.forward(m.skeleton, m.lrot, m.lpos_m)
    end = kinematics.end_site_positions(m.skeleton, grot, gpos)
    np.testing.assert_allclose(end[0, 0], expected_end, atol=1e-12)


def test_crlf_tabs_and_leading_dot_frame_time() -> None:
    text = (
        LEG.replace("\n", "\r\n").replace("  ", "\t").replace("Frame Time: 0.5", "Frame Time:\t.5")
    )
    m = bvh.parse(text, scale=0.01)
    assert m.frame_time_s == 0.5
    np.testing.assert_allclose(
        kinematics.positions(m), kinematics.positions(bvh.parse(LEG, scale=0.01))
    )


def test_z_up_file_becomes_y_up() -> None:
    text = LEG.replace("OFFSET 0 -10 0\n    CHANNELS 3", "OFFSET 0 0 -10\n    CHANNELS 3")
    text = text.replace("1 100 0 0 0 0 0 0 0\n", "0 0 100 0 0 0 0 0 0\n", 1)
    text = text.replace("Frames: 2", "Frames: 1").replace("1 100 0 90 0 0 0 0 90\n", "")
    m = bvh.parse(text, scale=0.01, up="z")
    # Z-up (x, y, z) -> Y-up (x, z, -y): the hips at z=100 cm end up 1 m above the floor.
    np.testing.assert_allclose(kinematics.positions(m)[0], [[0, 1.0, 0], [0, 0.9, 0]], atol=1e-12)


def test_six_channels_on_a_child_replace_its_offset() -> None:
    text = LEG.replace(
        "CHANNELS 3 Zrotation Xrotation Yrotation",
        "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
    )
    text = text.replace("1 100 0 0 0 0 0 0 0\n1 100 0 90 0 0 0 0 90", "0 100 0 0 0 0 0 -20 0 0 0 0")
    text = text.replace("Frames: 2", "Frames: 1")
    m = bvh.parse(text, scale=0.01)
    np.testing.assert_allclose(kinematics.positions(m)[0, 1], [0.0, 0.8, 0.0], atol=1e-12)


def test_write_read_round_trip_golden(tmp_path: Path) -> None:
    m = bvh.parse(LEG, scale=0.01)
    path = tmp_path / "leg.bvh"
    bvh_write.write(path, m)
    again = bvh.read(path)
    assert again.skeleton.names == m.skeleton.names
    assert again.skeleton.channels == m.skeleton.channels
    np.testing.assert_allclose(kinematics.positions(again), kinematics.positions(m), atol=1e-12)
    np.testing.assert_allclose(again.skeleton.end_offsets_m, m.skeleton.end_offsets_m)


def test_writer_refuses_to_drop_a_translation() -> None:
    m = bvh.parse(LEG, scale=0.01)
    lpos = m.lpos_m.copy()
    lpos[:, 1, 0] += 0.05  # knee translated, but it has no position channels
    moved = type(m)(m.skeleton, m.lrot, lpos, m.frame_time_s)
    with pytest.raises(ValueError, match="knee"):
        bvh_write.dumps(moved)


def _mutate(old: str, new: str) -> str:
    assert old in LEG
    return LEG.replace(old, new, 1)


BAD_FILES = [
    (
        "truncated MOTION block",
        _mutate("1 100 0 90 0 0 0 0 90\n", ""),
        20,
        "truncated MOTION block",
    ),
    ("too few values", _mutate("1 100 0 90 0 0 0 0 90", "1 100 0 90 0 0 0 0"), 20, "8 values"),
    (
        "too many values",
        _mutate("1 100 0 90 0 0 0 0 90", "1 100 0 90 0 0 0 0 90 4"),
        20,
        "10 values",
    ),
    (
        "unknown channel",
        _mutate("Zrotation Xrotation Yrotation\n", "Zrotation Xrotation Wrotation\n"),
        5,
        "unknown channel 'Wrotation'",
    ),
    ("NaN value", _mutate("1 100 0 90", "1 nan 0 90"), 20, "not finite"),
    ("not a number", _mutate("1 100 0 90", "1 1OO 0 90"), 20, "not a number: '1OO'"),
    ("absurd frame count", _mutate("Frames: 2", "Frames: 99999999999"), 17, "frame count"),
    ("negative frame time", _mutate("Frame Time: 0.5", "Frame Time: -0.5"), 18, "frame time"),
    ("missing brace", _mutate("  {\n    OFFSET 0 -10 0", "    OFFSET 0 -10 0"), 7, "expected '{'"),
    ("no MOTION", LEG.split("MOTION")[0], 16, "no MOTION section"),
    ("extra frame", _mutate("Frames: 2", "Frames: 1"), 20, "more frame lines"),
    (
        "hierarchy cut short",
        LEG.split("  JOINT knee")[0] + "MOTION\nFrames: 1\nFrame Time: 1\n0\n",
        5,
        "file ends",
    ),
]


@pytest.mark.parametrize(
    ("case", "text", "line", "message"), BAD_FILES, ids=[b[0] for b in BAD_FILES]
)
def test_bad_files_give_one_clear_error(case: str, text: str, line: int, message: str) -> None:
    with pytest.raises(bvh.BvhError) as info:
        bvh.parse(text, source="bad.bvh")
    err = info.value
    assert message in str(err), str(err)
    assert str(err).startswith(f"bad.bvh:{err.line}:")
    assert err.line == line, str(err)


def test_read_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "cut.bvh"
    path.write_text(LEG[:-30])
    with pytest.raises(bvh.BvhError, match=str(path)):
        bvh.read(path)
    binary = tmp_path / "binary.bvh"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(bvh.BvhError, match="not a text file"):
        bvh.read(binary)
