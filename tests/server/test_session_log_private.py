"""The supervisor token never reaches disk: not in the session log, whose files are 0600 in
a 0700 folder; a log without the token still replays."""

from __future__ import annotations

import stat
from pathlib import Path

import httpx

from sparring.bench.live import running
from sparring.server import config, record

TOKEN = "do-not-write-me-7f3a"
TRACKER_TOKEN = "nor-me-either-91c2"


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def _session(folder: Path) -> Path:
    with running(record_dir=str(folder), token=TOKEN, tracker_token=TRACKER_TOKEN) as live:
        r = httpx.post(
            f"http://127.0.0.1:{live.http_port}/api/character",
            json={"name": "kid"},
            headers={"Authorization": f"Bearer {TOKEN}"},
        )
        assert r.status_code == 202
    (log,) = folder.glob("session-*.jsonl")
    return log


def test_the_token_is_not_in_the_session_log_and_the_log_is_private(tmp_path: Path) -> None:
    folder = tmp_path / "state" / "sessions"  # made by the server
    log = _session(folder)
    assert TOKEN.encode() not in log.read_bytes()
    assert TRACKER_TOKEN.encode() not in log.read_bytes()
    header = next(iter(record.read(log)))
    assert "token" not in header["config"] and header["config"]["http_port"] == 0
    assert "tracker_token" not in header["config"]
    assert _mode(log) == 0o600 and _mode(folder) == 0o700
    assert [r["value"] for r in record.read(log) if r["k"] == "character"] == ["kid"]


def test_a_folder_others_could_read_is_closed_to_them(tmp_path: Path) -> None:
    folder = tmp_path / "sessions"
    folder.mkdir(mode=0o755)
    folder.chmod(0o755)  # as an older version left it (mkdir's mode is under the umask)
    log = _session(folder)
    assert _mode(folder) == 0o700 and _mode(log) == 0o600


def test_an_existing_log_file_is_made_private_too(tmp_path: Path) -> None:
    path = tmp_path / "session-x.jsonl"
    path.write_text("")
    path.chmod(0o644)
    log = record.SessionLog(path, config.Config(token=TOKEN))
    log.close()
    assert _mode(path) == 0o600 and TOKEN not in path.read_text()


def test_a_log_without_the_token_loads_as_a_configuration_for_replay(tmp_path: Path) -> None:
    log = _session(tmp_path / "s")
    header = next(iter(record.read(log)))
    cfg = config.load(None, {**header["config"], "record_dir": ""}, environ={})
    assert cfg.token is None and cfg.rate_hz == config.Config().rate_hz
