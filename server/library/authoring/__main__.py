"""``python -m sparring.server.library.authoring [OUT_DIR]``: regenerate every library clip."""

from __future__ import annotations

import argparse
import logging

from sparring.server.library.authoring.build import build_library, library_dir


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("out_dir", nargs="?", default=str(library_dir()))
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    entries = build_library(args.out_dir)
    logging.getLogger(__name__).info("wrote %d clips to %s", len(entries), args.out_dir)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
