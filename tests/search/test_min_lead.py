"""The search never starts a strike closer to its contact than a person's fastest
strikes take (search.clips.MIN_LEAD_S), on the built-in library and on real captures."""

from __future__ import annotations

import numpy as np
import pytest

from sparring.server import cli
from sparring.server.search import clips, commands
from sparring.server.search.database import Database
from tests.conftest import MOCAP


@pytest.fixture(scope="module")
def accad(tmp_path_factory: pytest.TempPathFactory) -> Database:
    path = tmp_path_factory.mktemp("lead") / "accad.npz"
    assert cli.main(["db", "build", str(MOCAP / "accad-male2"), "--out", str(path)]) == 0
    return commands.open_database(str(path))


def _leads_s(db: Database) -> dict[str, float]:
    """Per strike clip, the shortest start-to-contact time of any of its start poses."""
    out = {}
    for i, c in enumerate(db.clips):
        frames = db.pose_frame[db.pose_clip == i]
        if frames.size and c.kind in clips.MIN_LEAD_S:
            out[c.name] = (c.contact_frame - int(frames.max())) / 30.0  # both sources: 30 Hz
    return out


@pytest.mark.parametrize("source", ["library", "accad"])
def test_every_start_pose_leaves_the_least_lead(source: str, accad: Database) -> None:
    db = commands.open_database(None) if source == "library" else accad
    leads = _leads_s(db)
    assert len(leads) >= 16
    kinds = {c.name: c.kind for c in db.clips}
    for name, lead in leads.items():
        assert lead >= clips.MIN_LEAD_S[kinds[name]] - 1e-9, (name, lead)


def test_the_roundhouse_is_no_longer_entered_four_frames_before_contact(accad: Database) -> None:
    # Male2_G8_RoundhouseLeft was chosen from 4 frames before contact: the foot went from
    # the floor to head height in two frames.
    lead = _leads_s(accad)["Male2_G8_RoundhouseLeft"]
    assert lead >= clips.MIN_LEAD_S["kick"] and np.isclose(lead * 30, round(lead * 30))
