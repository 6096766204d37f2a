"""`sparring bench all` (measure everything, write bench/report/) and `sparring bench report`
(redraw the plots and REPORT.md from the JSON already there)."""

from __future__ import annotations

import argparse
from pathlib import Path

from sparring.server.cli import Command


def _configure_all(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, help="report folder (default: bench/report)")
    p.add_argument("--tiny", action="store_true", help="toy sizes: checks the pipeline, in ~1 min")


def _run_all(args: argparse.Namespace) -> int:
    import logging

    from sparring.bench import report

    logging.getLogger("sparring.bench.report").setLevel(logging.INFO)
    settings = report.Settings.tiny() if args.tiny else report.Settings()
    path = report.run_all(settings, args.out or report.DEFAULT_OUT)
    print(path)
    return 0


def _configure_report(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, help="report folder (default: bench/report)")


def _run_report(args: argparse.Namespace) -> int:
    from sparring.bench import report

    print(report.render(args.out or report.DEFAULT_OUT))
    return 0


def _configure_follow(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seconds", type=float, default=60.0, help="session length (default 60)")
    p.add_argument("--character", action="append", help="a character (default: all); repeat")
    p.add_argument("--db", action="append", help="builtin, or a folder under --mocap (default: "
                   "builtin and accad-male2); repeat")  # fmt: skip
    p.add_argument("--mocap", type=Path, help="the captures' folder (default: ../shared/mocap)")
    p.add_argument("--out", type=Path, default=Path("."), help="where the PNGs go (default: .)")


def _run_follow(args: argparse.Namespace) -> int:
    from sparring.bench import following

    dbs = tuple(args.db) if args.db else following.Settings().databases
    chars = tuple(args.character) if args.character else None
    settings = following.Settings(args.seconds, chars, dbs)
    print(following.table(following.run(settings, args.mocap or following.DEFAULT_MOCAP,
                                        args.out)))  # fmt: skip
    return 0


COMMANDS = [
    Command(("bench", "all"), "run every benchmark and write bench/report/", _configure_all,
            _run_all),
    Command(("bench", "report"), "redraw bench/report/ from its JSON", _configure_report,
            _run_report),
    Command(("bench", "follow"), "the fighter following the synthetic user, read as a body",
            _configure_follow, _run_follow),
]  # fmt: skip
