"""Session recording: an append-only JSON-lines log of everything the world was given.

One line per record, in the order the world saw them: the header (format, version,
the configuration without the supervisor token), then head samples, marker clouds,
orders and character changes (with the server time they were applied at), every tick's
time, the ticks at which strikes started, and the events the world emitted (a refused
order's event keeps its reason). That is enough to recompute every output frame:
``sparring replay-session LOG`` feeds the same inputs to a fresh world at the same times
and checks that the same strikes come out.

Lines are written as they happen and flushed at least every ``FLUSH_S`` seconds, so
a ``kill -9`` loses at most the last second. JSON floats round-trip exactly. Logs are
this user's alone: files 0600 in a 0700 folder.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import stat
import time
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from sparring.protocol.messages import Event
from sparring.server.config import Config
from sparring.server.input.samples import MarkersSample, PoseSample

FORMAT = "sparring-session"
VERSION = 1
FLUSH_S = 0.5
logger = logging.getLogger(__name__)


class ParseError(ValueError):
    """A session log that cannot be replayed: names the file and the line."""


class SessionLog:
    """Writes one session's log; every method appends one line."""

    def __init__(self, path: Path, cfg: Config) -> None:
        self.path = path
        self._fh: IO[str] = open_private(path)
        self._flushed = time.monotonic()
        self._write(
            {
                "k": "session",
                "format": FORMAT,
                "version": VERSION,
                "wall_time": time.time(),
                "config": header_config(cfg),
            }
        )

    def _write(self, record: dict[str, Any]) -> None:
        self._fh.write(json.dumps(record, separators=(",", ":")) + "\n")

    def maybe_flush(self) -> None:
        """Flush if the last flush is older than ``FLUSH_S`` (called once per tick)."""
        now = time.monotonic()
        if now - self._flushed >= FLUSH_S:
            self._fh.flush()
            self._flushed = now

    def head(self, s: PoseSample) -> None:
        self._write(
            {
                "k": "head",
                "t": s.t_s,
                "body": s.body,
                "pos": s.pos_m.tolist(),
                "quat": s.quat.tolist(),
                "src": s.source,
                "tt": s.tracker_time_s,
            }
        )

    def markers(self, s: MarkersSample) -> None:
        self._write(
            {
                "k": "markers",
                "t": s.t_s,
                "pos": s.pos_m.tolist(),
                "ids": s.ids.tolist(),
                "q": s.quality.tolist(),
                "src": s.source,
                "tt": s.tracker_time_s,
            }
        )

    def request(self, kind: str, value: str, fighter_id: int | None, t_s: float) -> None:
        self._write({"k": kind, "t": t_s, "value": value, "fighter": fighter_id})

    def tick(self, t_s: float) -> None:
        self._write({"k": "tick", "t": t_s})

    def strike_start(self, fighter_id: int, t_s: float) -> None:
        self._write({"k": "strike_start", "t": t_s, "fighter": fighter_id})

    def event(self, e: Event) -> None:
        self._write(
            {
                "k": "event",
                "t": e.t_s,
                "kind": e.kind,
                "fighter": e.fighter_id,
                "order": e.order,
                "error_m": e.error_m,
                "reason": e.reason,  # why an order was refused (by the world or its planning)
                "extra": dict(e.extra),
            }
        )

    def close(self) -> None:
        self._fh.flush()
        self._fh.close()


def header_config(cfg: Config) -> dict[str, Any]:
    """The configuration as logged: everything a replay needs, never a token."""
    values = dataclasses.asdict(cfg)
    del values["token"], values["tracker_token"]
    return values


def open_private(path: Path) -> IO[str]:
    """``path`` for appending, readable by this user only (0600), in a 0700 folder.

    A folder of ours that others can read (made by an older version) is closed to them;
    a shared one (someone else's, or sticky like /tmp) is left alone, with a warning:
    the file itself is 0600 either way.
    """
    folder = path.parent
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    st = folder.stat()
    if st.st_mode & 0o077:
        if st.st_uid == os.getuid() and not st.st_mode & stat.S_ISVTX:
            folder.chmod(0o700)
        else:
            logger.warning("session logs in %s, which others can list", folder)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o600)
    os.fchmod(fd, 0o600)  # an existing file keeps its mode otherwise
    return os.fdopen(fd, "a", encoding="utf-8")


def new_path(folder: str | Path) -> Path:
    """A fresh log file name in ``folder`` (the start's wall-clock time, to the second)."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return Path(folder).expanduser() / f"session-{stamp}.jsonl"


def read(path: str | Path) -> Iterator[dict[str, Any]]:
    """The records of a log, header first; a torn last line (a crash) is dropped."""
    path = Path(path)
    with path.open(encoding="utf-8") as fh:
        lines = fh.readlines()
    for i, text in enumerate(lines, start=1):
        try:
            rec = json.loads(text)
        except json.JSONDecodeError:
            if i == len(lines):
                return  # the process died mid-line: everything before it stands
            raise ParseError(f"{path}:{i}: not a JSON record") from None
        if not isinstance(rec, dict) or "k" not in rec:
            raise ParseError(f"{path}:{i}: a record needs a kind 'k'")
        if i == 1 and (rec.get("format") != FORMAT or rec.get("version") != VERSION):
            raise ParseError(f"{path}:1: not a {FORMAT} log of version {VERSION}")
        yield rec
