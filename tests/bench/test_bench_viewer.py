"""`sparring bench viewer` end to end, briefly, as a user runs it: a real server, Debian's
Chromium, one page per body timed in turns; the figures are there and say what drew them
(the rates themselves are the benchmark's to report, not a test's to bound). In its own
process: Playwright's sync API cannot start inside the browser tests' running loop."""

from __future__ import annotations

import json
import subprocess
import sys

from sparring.bench import viewer


def test_the_viewer_bench_times_each_body_against_the_capsules() -> None:
    cmd = [sys.executable, "-m", "sparring.server.cli", "bench", "viewer", "--json",
           "--windows", "1", "--window-s", "1"]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=True)
    r = json.loads(done.stdout)
    assert "SwiftShader" in r["renderer"]
    bodies = r["bodies"]
    assert list(bodies) == ["capsules", "skin", "skin_high"]
    assert [bodies[b]["quality"] for b in ("skin", "skin_high")] == ["low", "high"]
    for figures in bodies.values():
        assert figures["fps_median"] > 0.5 and figures["frame_interval"]["runs"] >= 1
        assert figures["frame_interval"]["p50_ms"] <= figures["frame_interval"]["p99_ms"]
    assert bodies["capsules"]["ratio_fps_to_capsules"] == 1.0
    assert "x1.00 the capsules'" in viewer.table(r)
