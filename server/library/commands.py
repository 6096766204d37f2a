"""`sparring db info`: list the built-in motion library."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys

from sparring.server.cli import Command
from sparring.server.library import catalog


def _configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print JSON")


def _run(args: argparse.Namespace) -> int:
    clips = catalog.load_catalog()
    if args.json:
        doc = {"clips": [dataclasses.asdict(c) for c in clips]}
        json.dump(doc, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    for c in clips:
        side = c.side or "-"
        contact = "-" if c.contact_frame is None else str(c.contact_frame)
        print(
            f"{c.name:20s} {c.type:6s} {side:6s} {c.frames:4d} frames  contact {contact:>3s}  "
            f"{c.strike_joint or ''}"
        )
    return 0


COMMANDS = [Command(("db", "info"), "list the built-in motion library", _configure, _run)]
