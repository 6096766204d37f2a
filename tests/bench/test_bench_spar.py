"""`sparring bench spar` end to end, briefly, as a user runs it: a real server, the real
synthetic attacker over OSC, the events off the stream. Its figures are the benchmark's to
report; this checks they are there, consistent, and measured on the punches thrown."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

from sparring.bench import spar


def test_the_spar_bench_measures_each_punch_thrown() -> None:
    cmd = [sys.executable, "-m", "sparring.server.cli", "bench", "spar", "--json",
           "--seconds", "12", "--levels", "5"]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=True)
    r = json.loads(done.stdout)["levels"]["5"]
    # Every punch that can touch the fighter is seen (one thrown from out of range while
    # the fighter walks in need not be).
    assert r["reaching"] >= 3 and r["reaching_detected"] == r["reaching"], r
    assert r["detected"] <= r["punches"]
    d, at_tick = r["detection"], r["detection_at_next_tick"]
    assert d["runs"] == r["detected"] and d["p50_ms"] <= d["p99_ms"]
    assert at_tick["p50_ms"] >= d["p50_ms"]  # the next tick never comes before the sample
    assert sum(r["outcomes"].values()) == r["reaching"]


def test_outcomes_come_from_the_punch_s_own_hand_and_time() -> None:
    punches = [{"body": "hand_left", "onset_mono_s": 10.0, "onset_s": 1.0, "end_s": 1.5,
                "reaches": True}]  # fmt: skip
    events = [
        {"kind": "strike_incoming", "t_s": 5.03, "limb": "hand_left"},
        {"kind": "defence_started", "t_s": 5.04, "limb": "hand_left"},
        {"kind": "fighter_hit", "t_s": 5.1, "limb": "hand_right"},  # the other hand
        {"kind": "strike_blocked", "t_s": 5.12, "limb": "hand_left"},
        {"kind": "fighter_hit", "t_s": 6.0, "limb": "hand_left"},  # after the punch's end
    ]
    r = spar.analyse(punches, events, offset_s=5.0, ticks=np.array([5.0, 5.0333, 5.0667]))
    assert r["outcomes"] == {"blocked": 1, "hit": 0, "clear": 0}
    assert round(r["detection"]["p50_ms"], 3) == 30.0
    assert round(r["detection_at_next_tick"]["p50_ms"], 3) == 33.3
    assert round(r["reaction"]["p50_ms"], 3) == 10.0
