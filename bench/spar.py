"""`sparring bench spar`: the user strikes back, measured from the outside.

A real server (its own process, a difficulty level) and a real synthetic attacker
(``sparring-replay --synthetic attacker``, its own process, head and both hands over OSC
at 120 Hz, punches at ``speed_m_s`` aimed at the fighter's head read from /api/state).
The server's events come off the stream WebSocket; the attacker writes each punch's
truth (onset on the same monotonic clock). Per punch:

- detection: ``strike_incoming`` of that hand minus the punch's onset (0.2 m/s), ms;
- baseline, from the same run: when the next tick after the deciding sample would have
  judged it (the session log's ticks): what waiting for the tick would cost;
- reaction: ``defence_started`` minus ``strike_incoming``;
- outcome: blocked (``strike_blocked``), hit (``fighter_hit``) or clear (neither), of the
  punches whose truth says they reach the head.
"""

from __future__ import annotations

import asyncio
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from sparring.bench import latency, stats
from sparring.bench.live import Remote, subprocess_server, wait_warm
from sparring.server import record

SRC = str(Path(__file__).resolve().parents[1] / "src")


@dataclass(frozen=True)
class Settings:
    seconds: float = 30.0
    speed_m_s: float = 6.0
    levels: tuple[int, ...] = (5, 1)
    seed: int = 0
    # The attacker's fist reaches this far from its shoulder: an arm (0.75 m) plus the
    # turn and lean of a real punch; the fighter keeps to its own striking band.
    reach_m: float = 0.95
    # As a boxer keeps range: each punch starts with the guard fist this far from the head.
    range_m: float = 0.6


def _clock_offset_s(port: int, tries: int = 7) -> float:
    """This process's monotonic clock minus the server's clock (same machine): of a few
    round trips, the quickest's midpoint (a busy server answering one late put the
    detection times off by tens of ms, some before the punch's onset)."""
    best = (np.inf, 0.0)
    for _ in range(tries):
        t0 = time.monotonic()
        server_s = float(httpx.get(f"http://127.0.0.1:{port}/api/state").json()["server_time_s"])
        t1 = time.monotonic()
        best = min(best, (t1 - t0, 0.5 * (t0 + t1) - server_s))
    return best[1]


def _attacker(live: Remote, s: Settings, truth: Path) -> subprocess.Popen[bytes]:
    cmd = [sys.executable, "-m", "sparring.clients.tracker_replay.cli", "--synthetic",
           "attacker", "--port", str(live.osc_port), "--server-http",
           f"http://127.0.0.1:{live.http_port}", "--punch-speed-m-s", str(s.speed_m_s),
           "--duration-s", str(s.seconds), "--seed", str(s.seed), "--truth", str(truth),
           "--reach-m", str(s.reach_m), "--range-m", str(s.range_m)]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([SRC, os.environ.get("PYTHONPATH", "")])}
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)


async def _session(live: Remote, s: Settings, truth: Path) -> list[dict[str, Any]]:
    sink: list[dict[str, Any]] = []
    stop = asyncio.Event()
    task = asyncio.create_task(latency.viewer(live.http_port, None, stop, events=sink))
    proc = await asyncio.to_thread(_attacker, live, s, truth)
    await asyncio.to_thread(proc.wait, s.seconds + 30)
    await asyncio.sleep(0.5)
    stop.set()
    await task
    return sink


def run_level(level: int, s: Settings) -> dict[str, Any]:
    """One server at ``level``, attacked for ``s.seconds``: the figures of its punches."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        extra = ("--no-replay", "--difficulty", str(level), "--record-dir", str(folder / "log"))
        with subprocess_server(*extra, stderr=subprocess.DEVNULL) as live:
            wait_warm(live.http_port)
            offset = _clock_offset_s(live.http_port)
            events = asyncio.run(_session(live, s, folder / "truth.jsonl"))
        punches = [json.loads(x) for x in (folder / "truth.jsonl").read_text().splitlines()]
        ticks = np.array(_tick_times(folder / "log"))
    return analyse(punches, events, offset, ticks)


def _tick_times(folder: Path) -> list[float]:
    (path,) = folder.glob("*.jsonl")
    return [r["t"] for r in record.read(path) if r.get("k") == "tick"]


def _of(punch: dict[str, Any], events: list[dict[str, Any]], offset_s: float) -> list[dict]:
    """The events of this punch's hand from its onset to its end (server clock)."""
    t0 = punch["onset_mono_s"] - offset_s
    t1 = t0 + punch["end_s"] - punch["onset_s"]
    return [e for e in events if e.get("limb") == punch["body"] and t0 - 0.05 <= e["t_s"] <= t1]


def _outcome(kinds: dict[str, Any]) -> str:
    if "strike_blocked" in kinds:
        return "blocked"
    return "hit" if "fighter_hit" in kinds else "clear"


def analyse(
    punches: list[dict[str, Any]], events: list[dict[str, Any]], offset_s: float, ticks: Any
) -> dict[str, Any]:
    """The figures of a run: ``punches`` (truth lines), stream ``events``, ``ticks`` (s)."""
    detect, at_tick, react, outcome = [], [], [], {"blocked": 0, "hit": 0, "clear": 0}
    reaching_seen = 0
    for p in punches:
        mine = _of(p, events, offset_s)
        kinds = {e["kind"]: e for e in mine}
        onset = p["onset_mono_s"] - offset_s
        if "strike_incoming" in kinds:
            seen = kinds["strike_incoming"]["t_s"]
            detect.append(seen - onset)
            later = ticks[ticks >= seen]
            at_tick.append((later[0] if later.size else seen) - onset)
            if "defence_started" in kinds:
                react.append(kinds["defence_started"]["t_s"] - seen)
        if p["reaches"]:
            reaching_seen += "strike_incoming" in kinds
            got = (
                "blocked"
                if "strike_blocked" in kinds
                else "hit"
                if "fighter_hit" in kinds
                else "clear"
            )
            outcome[got] += 1
    reaching = max(sum(outcome.values()), 1)
    return {
        "punches": len(punches), "detected": len(detect), "reaching": sum(outcome.values()),
        "reaching_detected": reaching_seen,
        "detection": stats.summary(np.array(detect or [np.nan]), "ms"),
        "detection_at_next_tick": stats.summary(np.array(at_tick or [np.nan]), "ms"),
        "ratio_to_tick_baseline": stats.ratio_to_baseline(np.array(detect), np.array(at_tick))
        if detect else None,
        "reaction": stats.summary(np.array(react or [np.nan]), "ms"),
        "outcomes": outcome,
        "defended_share": (outcome["blocked"] + outcome["clear"]) / reaching,
    }  # fmt: skip


def run(s: Settings) -> dict[str, Any]:
    return {
        "settings": s.__dict__,
        "levels": {str(level): run_level(level, s) for level in s.levels},
    }


def table(out: dict[str, Any]) -> str:
    """One line per difficulty level, as ``sparring bench spar`` prints it."""
    lines = []
    for level, r in out["levels"].items():
        d, b = r["detection"], r["detection_at_next_tick"]
        lines.append(
            f"difficulty {level}: {r['punches']} punches, {r['detected']} seen, "
            f"detection p50 {d['p50_ms']:.1f} / p99 {d['p99_ms']:.1f} ms "
            f"(at the next tick it would be {b['p50_ms']:.1f} / {b['p99_ms']:.1f}, "
            f"ratio {r['ratio_to_tick_baseline'] or float('nan'):.2f}), reaction p50 "
            f"{r['reaction']['p50_ms']:.1f} ms, of {r['reaching']} reaching: {r['outcomes']}, "
            f"defended {r['defended_share']:.2f}"
        )
    return "\n".join(lines)


def main(as_json: bool, s: Settings) -> int:
    out = run(s)
    print(json.dumps(out, indent=2) if as_json else table(out))
    return 0
