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


def test_the_report_judges_the_written_motion_against_the_quality_targets(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A built-in punch meets every target; accad's uppercut to a giant's head-high target
    flips its elbow (issue 11's strict xfail) and the report says so, with the figure."""
    db = tmp_path / "accad.npz"
    assert main(["db", "build", str(MOCAP / "accad-male2"), "--out", str(db)]) == 0
    capsys.readouterr()
    base = ["strike", "--order", "punch-left", "--out", str(tmp_path / "s.bvh"), "--json",
            "--character", "giant"]  # fmt: skip
    assert main([*base, "--target=0.1,1.4,0.6"]) == 0
    good = json.loads(capsys.readouterr().out)
    assert good["misses"] == [] and good["quality"]["hit_m"] < 0.01
    assert main([*base, "--target=0.14,1.55,0.57", "--db", str(db)]) == 0
    bad = json.loads(capsys.readouterr().out)
    assert bad["clip"] == "Male2_E7_UppercutLeft" and bad["quality"]["flips"] >= 1
    assert any(m.startswith("flips ") and "(<= 0)" in m for m in bad["misses"]), bad["misses"]
    text = [a for a in base if a != "--json"]
    assert main([*text, "--target=0.14,1.55,0.57", "--db", str(db)]) == 0
    assert "motion quality: misses flips" in capsys.readouterr().out
