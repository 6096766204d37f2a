"""Automatic annotation: hand-checkable synthetic clips, then every ACCAD and Bandai take."""

from __future__ import annotations

import json
import re
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from sparring.server.library import annotate as A  # noqa: N812
from sparring.server.motion import bvh, characters, joint_map, kinematics, units

MOCAP = Path(__file__).resolve().parents[2].parent / "shared" / "mocap"
ACCAD = sorted((MOCAP / "accad-male2").glob("*.bvh"))
BANDAI = MOCAP / "bandai-namco-1"
DT_S = 1.0 / 30.0

# README "computed" times (s) of the kicks' foot peaks and the punches' extension peaks.
README_CONTACT_S = {
    "G2_FrontKick": 0.77, "G1_SidekickLeadingLeft": 1.2, "G3_SidekickLeadingRight": 0.8,
    "G8_RoundhouseLeft": 0.8, "G9_RoundhouseRight": 0.4, "G14_RoundhouseBodyLeft": 0.7,
    "G15_RoundhouseBodyRight": 0.67, "G17_PushKickLeft": 2.6, "G18_PushKickRight": 0.63,
    "E1_JabLeft": 1.17, "E2_JabRight": 0.8, "E3_CrossLeft": 0.8, "E4_CrossRight": 0.7,
    "E5_HookLeft": 0.97, "E6_HookRight": 1.1, "E16_BodyJabLeft": 0.7, "E15_BodyJabRight": 0.8,
}
# Levels away from the thresholds (hooks land at 0.69-0.71 x height: README calls them high).
EXPECTED_LEVEL = {
    "G2_FrontKick": "middle", "G3_SidekickLeadingRight": "high", "G8_RoundhouseLeft": "high",
    "G9_RoundhouseRight": "high", "G17_PushKickLeft": "middle", "G18_PushKickRight": "middle",
    "E1_JabLeft": "high", "E3_CrossLeft": "high", "E4_CrossRight": "high",
    "E16_BodyJabLeft": "middle", "E15_BodyJabRight": "middle",
}


def expected_from_name(take: str) -> tuple[str, str | None]:
    """(type, side) that the ACCAD file name gives (G2 has no side: README computed right)."""
    side = m.group(1).lower() if (m := re.search(r"(Left|Right)", take)) else None
    if take.startswith("G"):
        return "kick", side or "right"
    if re.search(r"Jab|Cross|Hook|Uppercut", take):
        return "punch", side
    if "Block" in take:  # a defence since issue 13 (test_annotate_defences.py has the rest)
        return "defence", side
    if re.search(r"SideStep|Advance|Retreat", take):
        return "step", side
    return ("other" if take == "A1_Stand" else "guard"), None


@cache
def annotated(path: Path) -> tuple[A.Annotation, float]:
    m = bvh.read(path, scale=units.guess_scale_file(path))
    return A.annotate(m), m.frame_time_s


def take_of(path: Path) -> str:
    return path.stem.removeprefix("Male2_")


# --- tiny synthetic clips ---------------------------------------------------------------


def arm_distance(elbow_rad: np.ndarray, upper_m: float = 0.3, fore_m: float = 0.25) -> np.ndarray:
    """Shoulder -> fist distance of a 3-joint arm (shoulder, elbow, fist) by its elbow angle."""
    shoulder = np.zeros((len(elbow_rad), 3))
    elbow = shoulder + np.array([upper_m, 0.0, 0.0])
    fist = elbow + fore_m * np.stack([np.cos(elbow_rad), np.sin(elbow_rad), 0 * elbow_rad], 1)
    return np.linalg.norm(fist - shoulder, axis=1)


def test_three_joint_arm_contact_is_full_extension() -> None:
    # Elbow bent 90 degrees, straightened at frame 20, bent again: contact at 20.
    t = np.arange(40)
    bend = np.radians(90.0) * np.minimum(np.abs(t - 20) / 10.0, 1.0)
    d = arm_distance(bend)
    assert d.argmax() == 20 and d[20] == pytest.approx(0.55)
    peaks = A.strike_frames(d, DT_S, 0.05)
    assert peaks.tolist() == [20]
    assert A.contact_frame(d, DT_S, peaks) == 20


def test_three_joint_arm_double_strike() -> None:
    t = np.arange(80)
    bend = np.radians(90.0) * np.minimum(np.minimum(np.abs(t - 20), np.abs(t - 55)) / 10.0, 1.0)
    peaks = A.strike_frames(arm_distance(bend), DT_S, 0.05)
    assert peaks.tolist() == [20, 55]


def test_level_thresholds() -> None:
    assert [A.level_of(r) for r in (0.9, 0.75, 0.6, 0.45, 0.2)] == [
        "high", "high", "middle", "middle", "low",
    ]


def master_clip(frames: int = 60) -> tuple[np.ndarray, joint_map.JointMap, float]:
    """Our humanoid standing still in its T-pose, facing +Z (so +X is its left)."""
    char = characters.library()["master"]
    jm = joint_map.detect(char.skeleton)
    rest = kinematics.rest_positions(char.skeleton)
    return np.repeat(rest[None], frames, axis=0), jm, char.height_m


def pulse(frames: int, at: int, width: float = 4.0) -> np.ndarray:
    return np.exp(-(((np.arange(frames) - at) / width) ** 2))


def test_synthetic_punch() -> None:
    p, jm, h = master_clip()
    p[:, jm["fist_left"], 2] += 0.45 * pulse(60, 30)  # the left fist shoots forward
    a = A.annotate_positions(p, DT_S, jm, h)
    assert (a.type, a.side, a.strike_joint, a.contact_frame) == ("punch", "left", "LeftFist", 30)
    assert a.contact_frames == (30,) and a.support_joint is None
    assert a.level == "high"  # T-pose fists are at shoulder height, 0.82 x height


def test_synthetic_kick() -> None:
    p, jm, h = master_clip()
    p[:, jm["toe_tip_right"], 1] += 1.1 * pulse(60, 25)
    p[:, jm["toe_tip_right"], 2] += 0.5 * pulse(60, 25)
    a = A.annotate_positions(p, DT_S, jm, h)
    assert (a.type, a.side, a.strike_joint) == ("kick", "right", "RightToeTip")
    assert a.contact_frame == 25 and a.support_joint == "LeftToeBase"
    assert a.contact_height_m == pytest.approx(1.1)  # above the lowest foot joint


def test_synthetic_side_step_and_stillness() -> None:
    p, jm, h = master_clip()
    assert A.annotate_positions(p, DT_S, jm, h).type == "guard"  # T-pose arms are "up"
    p[..., 0] += np.linspace(0.0, 0.6, 60)[:, None]  # the whole body moves to its left
    a = A.annotate_positions(p, DT_S, jm, h)
    assert (a.type, a.side, a.contact_frame) == ("step", "left", None)


def test_annotation_checks_and_serialises() -> None:
    p, jm, h = master_clip()
    a = A.annotate_positions(p, DT_S, jm, h)
    assert json.loads(json.dumps(a.to_dict()))["type"] == "guard"
    with pytest.raises(ValueError, match="clip type"):
        A.Annotation("dance", None, None, None, None, 1.7, None, 0.5)
    with pytest.raises(ValueError, match="shape"):
        A.annotate_positions(p[0], DT_S, jm, h)


# --- real takes ------------------------------------------------------------------------


@pytest.mark.parametrize("path", ACCAD, ids=take_of)
def test_accad_type_and_side_follow_the_file_name(path: Path) -> None:
    a, _ = annotated(path)
    assert (a.type, a.side) == expected_from_name(take_of(path))
    assert 1.5 <= a.actor_height_m <= 1.95


@pytest.mark.parametrize("take", sorted(README_CONTACT_S))
def test_accad_contact_times_match_the_readme(take: str) -> None:
    a, dt = annotated(MOCAP / "accad-male2" / f"Male2_{take}.bvh")
    assert a.contact_frame is not None
    assert a.contact_frame * dt == pytest.approx(README_CONTACT_S[take], abs=0.2)
    kind, side = expected_from_name(take)
    joint = {"kick": "ToeBase", "punch": "Hand"}[kind]
    assert a.strike_joint == f"{side.capitalize()}{joint}" if side else False
    if kind == "kick":
        assert a.support_joint == ("LeftToeBase" if side == "right" else "RightToeBase")


@pytest.mark.parametrize("take", sorted(EXPECTED_LEVEL))
def test_accad_levels(take: str) -> None:
    a, _ = annotated(MOCAP / "accad-male2" / f"Male2_{take}.bvh")
    assert a.level == EXPECTED_LEVEL[take]


@pytest.mark.parametrize("take", ["E7_UppercutLeft", "E8_UppercutRight"])
def test_uppercut_contact_is_at_the_top_not_the_dip(take: str) -> None:
    a, _ = annotated(MOCAP / "accad-male2" / f"Male2_{take}.bvh")
    assert a.contact_height_m is not None and a.contact_height_m > 0.85 * a.actor_height_m
    assert "rising strike (moves up more than out)" in a.notes


def test_bandai_kick_take_has_three_right_kicks() -> None:
    a, dt = annotated(BANDAI / "dataset-1_kick_normal_001.bvh")
    assert (a.type, a.side, a.strike_joint) == ("kick", "right", "Toes_R")
    assert a.support_joint == "Toes_L"
    times = np.array(a.contact_frames) * dt
    np.testing.assert_allclose(times, [2.0, 6.47, 10.83], atol=0.2)
    assert a.level == "middle"
    assert 1.5 <= a.actor_height_m <= 1.95


@pytest.mark.parametrize(
    ("name", "side", "first_s", "last_s"),
    [("punch_normal_001", "left", 0.9, 6.7), ("punch_normal_002", "right", 1.8, 8.4)],
)
def test_bandai_punch_takes(name: str, side: str, first_s: float, last_s: float) -> None:
    a, dt = annotated(BANDAI / f"dataset-1_{name}.bvh")
    assert (a.type, a.side) == ("punch", side)
    times = np.array(a.contact_frames) * dt
    assert len(times) == 5
    assert times[0] == pytest.approx(first_s, abs=0.2)
    assert times[-1] == pytest.approx(last_s, abs=0.2)


@pytest.mark.parametrize("name", ["walk_normal_001", "walk-left_normal_001"])
def test_bandai_walks_are_steps(name: str) -> None:
    a, _ = annotated(BANDAI / f"dataset-1_{name}.bvh")
    assert (a.type, a.side) == ("step", None)  # walk-left turns and walks forward
