"""The `sparring` command line.

Each part of the program declares its own subcommands in a ``commands`` module
(a list ``COMMANDS`` of ``Command``); this module only assembles them into one
argparse tree, so ``sparring db info`` and ``sparring db build`` can live beside
the code they drive.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass

#: The modules that declare subcommands, in help order.
COMMAND_MODULES = (
    "sparring.server.motion.commands",
    "sparring.server.library.commands",
    "sparring.server.search.commands",
    "sparring.server.adapt.commands",
    "sparring.server.quality.commands",
    "sparring.server.commands",
    "sparring.bench.commands",
)


GROUP_HELP = {"db": "the motion database: info, build", "bench": "benchmarks (not tests)"}


@dataclass(frozen=True)
class Command:
    """One subcommand: ``path`` such as ``("db", "info")``; ``run`` returns the exit code."""

    path: tuple[str, ...]
    help: str
    configure: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


def _commands() -> list[Command]:
    found: list[Command] = []
    for name in COMMAND_MODULES:
        found.extend(importlib.import_module(name).COMMANDS)
    return found


def build_parser(commands: Sequence[Command]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sparring", description=__doc__.splitlines()[0])
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more logging")
    groups: dict[tuple[str, ...], argparse._SubParsersAction[argparse.ArgumentParser]] = {}
    parsers: dict[tuple[str, ...], argparse.ArgumentParser] = {(): parser}
    for cmd in commands:
        for depth in range(1, len(cmd.path) + 1):
            key = cmd.path[:depth]
            if key in parsers:
                continue
            parent = key[:-1]
            if parent not in groups:
                groups[parent] = parsers[parent].add_subparsers(
                    dest=f"cmd{len(parent)}", required=True
                )
            leaf = depth == len(cmd.path)
            text = cmd.help if leaf else GROUP_HELP.get(key[-1])
            parsers[key] = groups[parent].add_parser(key[-1], help=text)
        cmd.configure(parsers[cmd.path])
        parsers[cmd.path].set_defaults(_run=cmd.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser(_commands())
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        return int(args._run(args))
    except (OSError, ValueError) as exc:
        # Bad files and bad arguments end with one clear line, not a traceback.
        if args.verbose:
            raise
        print(f"sparring: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
