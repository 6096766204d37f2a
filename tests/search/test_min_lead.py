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


@pytest.mark.parametrize(
    ("flags", "contact", "lead", "want"),
    [
        ("BBBBBBLL..", 9, 2, 4),  # the last frame with both feet down is 5
        ("BBBBBBBBBB", 9, 2, 2),  # both down throughout: the time rule decides
        ("BBB.BBBL..", 9, 3, 3),  # the time rule's own start (6) is a stance already
        ("RRRRRR....", 9, 2, 2),  # never both down: the time rule
    ],
)
def test_a_strike_starts_from_a_stance(flags: str, contact: int, lead: int, want: int) -> None:
    planted = np.array([[c in "BL", c in "BR"] for c in flags])
    assert clips.stance_lead(planted, contact, lead) == want


def test_the_push_kick_starts_before_its_skip_in(accad: Database) -> None:
    # Male2_G17_PushKickLeft: the rear foot skips in 0.6-0.3 s before contact and the
    # kicking foot lifts 0.37 s before it; a start after either threw the feet.
    i = [c.name for c in accad.clips].index("Male2_G17_PushKickLeft")
    frames = accad.pose_frame[accad.pose_clip == i]
    assert accad.clips[i].contact_frame - int(frames.max()) >= 18  # 0.6 s at 30 Hz
