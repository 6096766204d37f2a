"""`sparring db info`: list the built-in motion library, or the clips of a database file."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from typing import Any

from sparring.server.cli import Command
from sparring.server.library import catalog

DEFENCE_KEYS = ("defence", "zone", "block_joint", "cover_frame")


def _configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--db", help="a database file (`sparring db build`): list its clips")
    p.add_argument("--json", action="store_true", help="print JSON")


def database_clips(path: str) -> list[dict[str, Any]]:
    """The clips of a database file as the library lists its own (a non-strike's strike
    joint and contact frame None; a defence's fields, None for the rest)."""
    from sparring.server.search import dbfile

    db = dbfile.load(path)
    return [
        {
            "name": c.name, "type": c.kind, "side": c.side, "frames": int(frames),
            "strike_joint": c.strike_joint or None,
            "contact_frame": c.contact_frame if c.contact_frame >= 0 else None,
            **{k: getattr(c, k) for k in DEFENCE_KEYS},
        }
        for c, frames in zip(db.clips, db.clip_frames, strict=True)
    ]  # fmt: skip


def _row(c: dict[str, Any]) -> str:
    side = c["side"] or "-"
    contact = "-" if c["contact_frame"] is None else str(c["contact_frame"])
    row = f"{c['name']:20s} {c['type']:7s} {side:6s} {c['frames']:4d} frames  contact {contact:>3s}"
    if c["type"] == "defence":
        arm = c["block_joint"] or ""
        return f"{row}  {c['defence']} {c['zone']} cover {c['cover_frame']} {arm}".rstrip()
    return f"{row}  {c['strike_joint'] or ''}".rstrip()


def _run(args: argparse.Namespace) -> int:
    if args.db:
        clips = database_clips(args.db)
    else:
        clips = [dataclasses.asdict(c) for c in catalog.load_catalog()]
    if args.json:
        json.dump({"clips": clips}, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    for c in clips:
        print(_row(c))
    return 0


COMMANDS = [
    Command(
        ("db", "info"),
        "list the built-in motion library (or a database file's clips)",
        _configure,
        _run,
    )
]
