from __future__ import annotations

import json
import subprocess
import sys


def test_db_info_json_lists_the_library() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "sparring.server.cli", "db", "info", "--json"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    clips = json.loads(out)["clips"]
    for c in clips:
        assert {
            "name",
            "type",
            "side",
            "frames",
            "frame_time_s",
            "strike_joint",
            "contact_frame",
        } <= set(c)
        assert c["type"] in ("kick", "punch", "guard", "step", "defence")
        assert c["side"] in ("left", "right", None)
    strikes = [c for c in clips if c["type"] in ("kick", "punch")]
    # The paper's split: for each side 4 kicks and 4 punches.
    for kind in ("kick", "punch"):
        for side in ("left", "right"):
            assert len([c for c in strikes if c["type"] == kind and c["side"] == side]) >= 4
    assert all(0 < c["contact_frame"] < c["frames"] for c in strikes)
    assert {"guard", "step-forward", "step-back", "step-left", "step-right"} <= {
        c["name"] for c in clips
    }
    defences = [c for c in clips if c["type"] == "defence"]  # issue 13: 4 blocks, 3 evasions
    assert len([c for c in defences if c["defence"] == "block"]) >= 4
    assert len([c for c in defences if c["defence"] in ("slip", "duck")]) >= 3
    assert all(0 < c["cover_frame"] < c["frames"] for c in defences)
