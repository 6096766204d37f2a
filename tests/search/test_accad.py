"""A database built from real capture (ACCAD Male2, cm, bladed stance, auto-annotated)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sparring.server.cli import main
from sparring.server.search import dbfile, query
from tests.conftest import MOCAP


@pytest.fixture(scope="module")
def accad_db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("db") / "accad.npz"
    assert main(["db", "build", str(MOCAP / "accad-male2"), "--out", str(out)]) == 0
    return out


def test_accad_database_builds_and_answers(accad_db: Path) -> None:
    db = dbfile.load(accad_db)
    assert len(db.clips) == 28 and 1.6 < db.actor_height_m < 1.95
    kinds = {c.name: c.kind for c in db.clips}
    assert kinds["Male2_G8_RoundhouseLeft"] == "kick" and kinds["Male2_E1_JabLeft"] == "punch"
    posture = db.poses[0].astype(float)
    r = query.search(db, "kick-left", np.array([0.3, 1.0, 0.6]), posture, 1.8)
    info = db.clips[r.clip_index]
    assert (info.kind, info.side) == ("kick", "left") and np.isfinite(r.cost)


def test_search_cli_with_the_accad_database(
    accad_db: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import json

    argv = [
        "search",
        "--order",
        "punch-right",
        "--target",
        "0,1.5,0.6",
        "--db",
        str(accad_db),
        "--json",
    ]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    keys = {"clip", "start_frame", "cost", "d_q", "d_c", "reachable", "search_ms", "candidates",
            "pruned_by_box"}  # fmt: skip
    assert keys <= set(out) and out["clip"].startswith("Male2_")
