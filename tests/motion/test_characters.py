from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sparring.server.motion import characters, humanoid, kinematics


@pytest.fixture(scope="module")
def lib() -> dict[str, characters.Character]:
    return characters.library()


def test_at_least_five_characters_within_the_height_range(
    lib: dict[str, characters.Character],
) -> None:
    assert len(lib) >= 5
    heights = [c.height_m for c in lib.values()]
    assert min(heights) >= 1.45 and max(heights) <= 2.05
    assert max(heights) - min(heights) > 0.5
    assert characters.DEFAULT_CHARACTER in lib


def test_rest_pose_height_matches_the_file_and_feet_touch_the_floor(
    lib: dict[str, characters.Character],
) -> None:
    for c in lib.values():
        grot, gpos = kinematics.forward(
            c.skeleton, np.tile([0.0, 0, 0, 1], (c.skeleton.n_joints, 1)), c.skeleton.offsets_m
        )
        top = kinematics.end_site_positions(c.skeleton, grot, gpos)[0, 1]
        assert abs(top - c.height_m) < characters.HEIGHT_TOLERANCE_M, c.name
        assert abs(gpos[:, 1].min() - humanoid.TOE_BASE_HEIGHT_M) < 1e-9


def test_proportions_differ_not_only_a_uniform_scale(lib: dict[str, characters.Character]) -> None:
    def ratios(c: characters.Character) -> np.ndarray:
        s = c.segments_m
        legs = s["thigh"] + s["shin"]
        arms = s["upper_arm"] + s["forearm"]
        return np.array(
            [
                legs / c.height_m,
                arms / c.height_m,
                s["clavicle"] / c.height_m,
                s["head"] / c.height_m,
            ]
        )

    table = np.array([ratios(c) for c in lib.values()])
    # Each ratio varies across characters by more than 10 % of its mean.
    spread = (table.max(axis=0) - table.min(axis=0)) / table.mean(axis=0)
    assert np.all(spread > 0.10), spread


def test_strike_points_are_joints(lib: dict[str, characters.Character]) -> None:
    for c in lib.values():
        for order in ("kick-left", "kick-right", "punch-left", "punch-right"):
            joint = c.strike_joint(order)
            assert joint in c.skeleton.names
        # The left fist is on the character's left (+X) in the rest pose.
        pos = kinematics.rest_positions(c.skeleton)
        assert pos[c.skeleton.index(c.strike_joint("punch-left")), 0] > 0.5


def test_bad_character_files_are_named(tmp_path: Path) -> None:
    good = json.loads((characters.builtin_dir() / "master.json").read_text())
    (tmp_path / "liar.json").write_text(json.dumps({**good, "height_m": 1.9}))
    with pytest.raises(characters.CharacterError, match=r"liar\.json.*segments give 1\.750"):
        characters.library(tmp_path)
    (tmp_path / "liar.json").write_text("{not json")
    with pytest.raises(characters.CharacterError, match=r"liar\.json"):
        characters.library(tmp_path)


def test_cli_lists_characters_as_json(lib: dict[str, characters.Character]) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "sparring.server.cli", "characters", "--json"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    doc = json.loads(out)
    assert [d["name"] for d in doc] == list(lib)
    for d in doc:
        assert set(d) == {"name", "height_m", "segments_m"}
        assert set(d["segments_m"]) == set(humanoid.SEGMENTS) | {"head"}
