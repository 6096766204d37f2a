"""`sparring strike`: the report agrees with forward kinematics on the written BVH."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sparring.server.cli import main
from sparring.server.motion import bvh, kinematics
from tests.conftest import MOCAP


@pytest.mark.parametrize(("order", "target", "character"), [
    ("punch-left", "0.1,1.4,0.6", "master"),
    ("kick-right", "-0.1,0.9,0.7", "kid"),
])
def test_strike_writes_a_bvh_whose_fk_matches_the_report(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], order: str, target: str, character: str
) -> None:
    out = tmp_path / "out.bvh"
    argv = ["strike", "--order", order, f"--target={target}", "--character", character,
            "--out", str(out), "--json"]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    m = bvh.read(out)
    _, gpos = kinematics.forward(m.skeleton, m.lrot, m.lpos_m)
    hit = gpos[report["contact_frame"], m.skeleton.index(report["effector_joint"])]
    assert np.allclose(hit, report["effector_at_contact_m"], atol=1e-5)
    assert report["error_m"] == pytest.approx(np.linalg.norm(hit - np.array(report["target_m"])),
                                              abs=1e-5)
    assert report["reachable"] and report["error_m"] < 0.01
    assert gpos[..., 1].min() > -0.005
    speed = np.linalg.norm(np.diff(gpos, axis=0), axis=-1) / m.frame_time_s
    assert speed.max() < 12.0  # m/s: no pop at the blend boundaries (a strike peaks ~8 m/s)


def test_the_report_judges_the_written_motion_and_falls_back_past_a_clip_that_misses(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A built-in punch meets every target. On accad, the search's best clip for a giant's
    head-high left punch is the uppercut, whose elbow flips: the report says it was passed
    over, with the figure, and the cross played instead meets every target."""
    db = tmp_path / "accad.npz"
    assert main(["db", "build", str(MOCAP / "accad-male2"), "--out", str(db)]) == 0
    capsys.readouterr()
    base = ["strike", "--order", "punch-left", "--out", str(tmp_path / "s.bvh"), "--json",
            "--character", "giant"]  # fmt: skip
    assert main([*base, "--target=0.1,1.4,0.6"]) == 0
    good = json.loads(capsys.readouterr().out)
    assert good["misses"] == [] and good["quality"]["hit_m"] < 0.01 and good["rejected"] == []
    assert main([*base, "--target=0.14,1.55,0.57", "--db", str(db)]) == 0
    fell = json.loads(capsys.readouterr().out)
    [passed] = fell["rejected"]
    assert passed["clip"] == "Male2_E7_UppercutLeft"
    assert any(m.startswith("flips ") and "(<= 0)" in m for m in passed["misses"]), passed
    assert fell["clip"] != passed["clip"] and fell["misses"] == [] and not fell["refused"]
    assert fell["quality"]["flips"] == 0 and fell["quality"]["hit_m"] < 0.01
    text = [a for a in base if a != "--json"]
    assert main([*text, "--target=0.14,1.55,0.57", "--db", str(db)]) == 0
    said = capsys.readouterr().out
    assert "passed over Male2_E7_UppercutLeft: misses flips" in said
    assert "motion quality: every target met" in said


def test_a_strike_no_clip_can_play_believably_is_refused_and_nothing_is_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Bandai's only right kick flips an elbow on the kid's head-high target, and its
    mirror is a left kick: the order is refused (exit 1) with the clip and the figure."""
    db = tmp_path / "bandai.npz"
    argv = ["db", "build", str(MOCAP / "bandai-namco-1"), "--mirror", "--out", str(db)]
    assert main(argv) == 0
    capsys.readouterr()
    out = tmp_path / "k.bvh"
    base = ["strike", "--order", "kick-right", "--character", "kid", "--db", str(db),
            "--target=-0.12,0.83,0.54", "--out", str(out)]  # fmt: skip
    assert main([*base, "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["refused"] and not out.exists()
    [tried] = report["rejected"]
    assert tried["clip"] == "dataset-1_kick_normal_001"
    assert any(m.startswith("flips ") for m in tried["misses"])
    assert main(base) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("refused: no clip for kick-right meets")
    assert "dataset-1_kick_normal_001 misses flips" in err[0]
