"""Sessions are recorded; a replay reproduces the strikes; kill -9 loses at most a second."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import time
from pathlib import Path

import httpx
import pytest

from sparring.bench.live import library, planner, running, subprocess_server
from sparring.server import cli, record
from sparring.server.motion import bvh, characters, kinematics
from sparring.server.replay_session import replay

from .test_serve_live import AUTH, HEAD, _hold_head_until_in_range, _keep_head


def test_a_recorded_session_replays_to_the_same_strikes(tmp_path: Path) -> None:
    with running(record_dir=str(tmp_path)) as live:
        base = f"http://127.0.0.1:{live.http_port}"

        async def session() -> None:
            await _hold_head_until_in_range(live, HEAD)
            keep = asyncio.create_task(_keep_head(live, HEAD, 6.0))
            async with httpx.AsyncClient() as http:
                await http.post(f"{base}/api/orders", json={"order": "punch-left"}, headers=AUTH)
                await asyncio.sleep(0.25)
                await http.post(f"{base}/api/character", json={"name": "lanky"}, headers=AUTH)
                await asyncio.sleep(2.5)
                await http.post(f"{base}/api/orders", json={"order": "kick-right"}, headers=AUTH)
            await keep

        asyncio.run(session())
    logs = list(tmp_path.glob("session-*.jsonl"))
    assert len(logs) == 1
    outcome = replay(logs[0], library(), characters.library(), planner())
    assert len(outcome.logged) == 2, outcome.to_dict()
    assert [s.order for s in outcome.logged] == ["punch-left", "kick-right"]
    assert outcome.same, outcome.to_dict()
    _exported_as_bvh(logs[0], tmp_path / "bvh")


def _exported_as_bvh(log: Path, out: Path) -> None:
    """``replay-session --bvh``: a file per stretch of one character, at the server's rate,
    whose FK is what the world showed (checked against the side file's frame times)."""
    assert cli.main(["replay-session", str(log), "--bvh", str(out)]) == 0
    files = sorted(out.glob("fighter0-*.bvh"))
    assert [f.stem.split("-", 2)[2] for f in files] == ["master", "lanky"]
    for f in files:
        side = json.loads(f.with_suffix(".json").read_text())
        m = bvh.read(f)
        assert m.frame_time_s == pytest.approx(1 / side["rate_hz"], rel=1e-6)
        span_s = side["end_s"] - side["start_s"]
        assert m.n_frames == pytest.approx(span_s * side["rate_hz"], abs=1)
        assert m.skeleton.names == characters.library()[side["character"]].skeleton.names
        feet = kinematics.positions(m)[:, m.skeleton.index("LeftToeBase"), 1]
        assert feet.min() > -0.01 and side["first_frame_id"] < side["last_frame_id"]


def test_a_torn_log_still_reads_and_a_bad_one_is_named(tmp_path: Path) -> None:
    good = tmp_path / "s.jsonl"
    good.write_text(
        '{"k":"session","format":"sparring-session","version":1,"config":{}}\n'
        '{"k":"tick","t":0.0}\n{"k":"ti'
    )
    assert [r["k"] for r in record.read(good)] == ["session", "tick"]
    bad = tmp_path / "b.jsonl"
    bad.write_text('{"k":"session","format":"other","version":1}\n')
    with pytest.raises(record.ParseError, match=r"b\.jsonl:1"):
        list(record.read(bad))


def test_kill_minus_nine_loses_at_most_the_last_second(tmp_path: Path) -> None:
    with subprocess_server("--replay", "--record-dir", str(tmp_path)) as remote:
        time.sleep(2.5)
        t_server = httpx.get(f"http://127.0.0.1:{remote.http_port}/api/state").json()[
            "server_time_s"
        ]
        children = _children(remote.process.pid)
        assert children, "the server plans strikes in a process of its own"
        os.kill(remote.process.pid, signal.SIGKILL)
        remote.process.wait(5)
    # Its planning process notices and stops by itself.
    deadline = time.monotonic() + 5
    while any(Path(f"/proc/{pid}").exists() for pid in children) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(Path(f"/proc/{pid}").exists() for pid in children), "orphan planning process"
    logs = list(tmp_path.glob("session-*.jsonl"))
    assert len(logs) == 1
    ticks = [r["t"] for r in record.read(logs[0]) if r["k"] == "tick"]
    heads = [r for r in record.read(logs[0]) if r["k"] == "head"]
    assert heads, "the simulated user's head samples are in the log"
    assert ticks[-1] >= t_server - 1.0, (ticks[-1], t_server)


def _children(pid: int) -> list[int]:
    """Processes whose parent is ``pid`` (from /proc)."""
    out = []
    for status in Path("/proc").glob("[0-9]*/status"):
        try:
            text = status.read_text()
        except OSError:
            continue
        ppid = next((ln.split()[1] for ln in text.splitlines() if ln.startswith("PPid:")), "")
        if ppid == str(pid):
            out.append(int(status.parent.name))
    return out
