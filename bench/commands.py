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


COMMANDS = [
    Command(("bench", "all"), "run every benchmark and write bench/report/", _configure_all,
            _run_all),
    Command(("bench", "report"), "redraw bench/report/ from its JSON", _configure_report,
            _run_report),
]  # fmt: skip
