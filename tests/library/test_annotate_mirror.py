"""The annotation of a mirrored copy: what annotating the mirrored motion itself finds."""

from __future__ import annotations

import pytest

from sparring.server.library import annotate
from sparring.server.motion import bvh, mirror, units
from tests.conftest import MOCAP

TAKES = [
    "accad-male2/Male2_G9_RoundhouseRight.bvh",
    "accad-male2/Male2_E1_JabLeft.bvh",
    "accad-male2/Male2_E9_SideStepLeft.bvh",
    "bandai-namco-1/dataset-1_kick_normal_001.bvh",
    "bandai-namco-1/dataset-1_punch_normal_002.bvh",
]
KEYS = ("type", "side", "strike_joint", "support_joint", "contact_frame", "level")


@pytest.mark.parametrize("take", TAKES)
def test_mirrored_annotation_is_what_the_mirrored_motion_shows(take: str) -> None:
    path = MOCAP / take
    motion = bvh.read(path, scale=units.guess_scale_file(path))
    ann = annotate.annotate(motion).to_dict()
    assert annotate.one_sided(ann)
    plane = mirror.Plane(0.4, (0.1, 0.2))  # any vertical plane: annotation is frame-free
    seen = annotate.annotate(mirror.mirror(motion, plane)).to_dict()
    swapped = annotate.mirrored(ann, mirror.partner_names(motion.skeleton))
    assert {k: swapped[k] for k in KEYS} == {k: seen[k] for k in KEYS}
    assert swapped["side"] != ann["side"]
    assert swapped["contact_height_m"] == pytest.approx(seen["contact_height_m"], abs=1e-9)
    assert swapped["notes"][-1] == f"mirrored copy of a {ann['side']} clip"


def test_a_clip_without_a_side_is_not_one_sided() -> None:
    ann = {"type": "guard", "side": None, "strike_joint": None}
    assert not annotate.one_sided(ann)
    assert annotate.mirrored(ann, {})["side"] is None
