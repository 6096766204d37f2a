"""The offline driver: the annotated support foot, and the adaptation's own timing."""

from __future__ import annotations

import numpy as np
import pytest

from sparring.server.adapt import body as bd
from sparring.server.adapt import offline, pipeline
from sparring.server.library import catalog
from sparring.server.motion import characters


@pytest.mark.parametrize("name", ["punch-middle-left", "punch-high-right", "kick-low-left"])
def test_library_clips_carry_their_annotated_support_foot(name: str) -> None:
    clip = offline.load_clip(name, None)
    joint = catalog.clip_info(name).support_joint
    assert clip.support == ("LeftToeBase", "RightToeBase").index(str(joint))
    assert clip.moved(0.3, np.array([0.1, 0.0, 0.2])).support == clip.support


def test_a_punch_takes_the_annotated_foot_over_the_longest_planted_one() -> None:
    both = np.ones((20, 2), dtype=bool)  # both feet down all along: a tie, left wins
    assert pipeline.support_side("punch-left", both, 0, 19) == 0
    assert pipeline.support_side("punch-left", both, 0, 19, annotated=1) == 1
    assert pipeline.support_side("kick-left", both, 0, 19, annotated=0) == 1  # kicks: other foot


def test_support_joint_names_map_to_sides() -> None:
    assert pipeline.side_of("RightToeBase") == 1 and pipeline.side_of("LeftFoot") == 0
    assert pipeline.side_of(None) is None
    with pytest.raises(ValueError, match="neither"):
        pipeline.side_of("Hips")


def test_run_plants_the_annotated_foot_and_times_the_adaptation() -> None:
    name = "punch-middle-left"  # annotated RightToeBase; both feet stay down
    info = catalog.clip_info(name)
    clip = offline.load_clip(name, None)
    char = characters.library()["kid"]
    contact = int(info.contact_frame or 0)
    out = offline.run(clip, 0, contact, "punch-left", np.array([0.05, 1.2, 0.5]), char)
    assert out.support == 1
    assert out.adapt_s > 0.0
    tb = out.strike.gpos_m[..., bd.TOE_BASES[1], :]  # the right ball of the foot
    drift = np.linalg.norm((tb - tb[:1])[:, [0, 2]], axis=-1)
    assert drift.max() < 1e-9
