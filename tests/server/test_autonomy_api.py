"""The supervisor turns autonomous mode on and off over HTTP (token required); the session
log keeps it, and ``sparring serve --autonomous --difficulty N`` starts with it."""

from __future__ import annotations

import json
from pathlib import Path

import httpx

from sparring.bench.live import running
from sparring.server.cli import _commands, build_parser
from sparring.server.commands import load_config

AUTH = {"Authorization": "Bearer test-token"}


def test_autonomy_over_http_needs_the_token_and_is_logged(tmp_path: Path) -> None:
    with running(record_dir=str(tmp_path)) as live:
        base = f"http://127.0.0.1:{live.http_port}"
        assert httpx.get(f"{base}/api/state").json()["autonomous"] is False
        assert httpx.post(f"{base}/api/autonomy", json={"on": True}).status_code == 401
        assert httpx.get(f"{base}/api/state").json()["autonomous"] is False
        r = httpx.post(f"{base}/api/autonomy", json={"on": True}, headers=AUTH)
        assert r.status_code == 202 and r.json()["accepted"] is True
        assert httpx.get(f"{base}/api/state").json()["autonomous"] is True
        bad = httpx.post(f"{base}/api/autonomy", json={"on": "maybe"}, headers=AUTH)
        assert bad.status_code == 422
        httpx.post(f"{base}/api/autonomy", json={"on": False}, headers=AUTH)
        assert httpx.get(f"{base}/api/state").json()["autonomous"] is False
        log = live.server.log
        assert log is not None
        log.maybe_flush()
        path = log.path
    records = [json.loads(line) for line in path.read_text().splitlines()]
    assert [r["value"] for r in records if r["k"] == "autonomy"] == ["on", "off"]


def test_the_flags_set_autonomy_and_difficulty() -> None:
    args = build_parser(_commands()).parse_args(["serve", "--autonomous", "--difficulty", "5"])
    cfg = load_config(args)
    assert cfg.spar.autonomous and cfg.spar.difficulty == 5
    default = load_config(build_parser(_commands()).parse_args(["serve"]))
    assert not default.spar.autonomous and default.spar.difficulty == 3
