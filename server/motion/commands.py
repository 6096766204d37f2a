"""`sparring characters`: list the character library."""

from __future__ import annotations

import argparse
import json
import sys

from sparring.server.cli import Command
from sparring.server.motion import characters


def _configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--folder", help="a folder of character files instead of the built-in ones")


def _run(args: argparse.Namespace) -> int:
    chars = characters.library(args.folder)
    if args.json:
        json.dump([c.summary() for c in chars.values()], sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    for c in chars.values():
        default = " (default)" if c.name == characters.DEFAULT_CHARACTER else ""
        print(f"{c.name:10s} {c.height_m:5.2f} m  {c.description}{default}")
    return 0


COMMANDS = [Command(("characters",), "list the characters", _configure, _run)]
