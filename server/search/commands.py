"""`sparring db build`, `sparring search` and `sparring bench search`."""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from sparring.server.cli import Command
from sparring.server.motion import characters
from sparring.server.search import build, dbfile, features, progress, query, sources
from sparring.server.search.clips import ORDERS
from sparring.server.search.database import Database


def _configure_build(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "motions", nargs="*", help="folders of BVH files (default: the built-in library)"
    )
    p.add_argument(
        "--annotations", help="annotations JSON (clips absent from it are auto-annotated)"
    )
    p.add_argument("--out", required=True, help="database file to write")
    p.add_argument("--clusters", type=int, help="k of k-means (default: about sqrt(poses))")
    p.add_argument(
        "--mirror",
        action="store_true",
        help="add a mirrored copy of every one-sided clip (<clip>~mirror: a right kick "
        "gives a left one)",
    )


def _run_build(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    items = (
        sources.folders_items(args.motions, args.annotations)
        if args.motions
        else sources.library_items()
    )
    with progress.Bars() as bars:
        got = sources.collect(items, args.mirror, bars)
        config = build.BuildConfig(n_clusters=args.clusters)
        db = build.build(got.clips, got.actor_height_m, config, bars)
    dbfile.save(db, args.out, got.store)
    # the one line a log gets: what was built, from how much, how long it took
    summary = {"out": args.out, **db.summary(), "sources": len(items)}
    print(json.dumps({**summary, "seconds": round(time.perf_counter() - t0, 1)}), flush=True)
    return 0


def _target(text: str) -> np.ndarray:
    try:
        v = np.array([float(x) for x in text.split(",")])
    except ValueError:
        raise argparse.ArgumentTypeError(f"target must be X,Y,Z in metres, got {text!r}") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise argparse.ArgumentTypeError(f"target must be three finite numbers, got {text!r}")
    return v


def _configure_search(p: argparse.ArgumentParser) -> None:
    p.add_argument("--order", required=True, choices=ORDERS)
    p.add_argument("--target", required=True, type=_target, help="X,Y,Z metres, world frame")
    p.add_argument("--character", default=characters.DEFAULT_CHARACTER)
    p.add_argument("--pose", default="guard", help="built-in clip whose first frame is the posture")
    p.add_argument("--db", help="database file (default: build the built-in library in memory)")
    p.add_argument("--json", action="store_true", help="print JSON")


def pose_posture(character: characters.Character, clip: str) -> np.ndarray:
    """Posture (P, 3) of a built-in clip's first frame played on ``character``."""
    from sparring.server.library import catalog

    m = catalog.load_motion(clip)
    skel = character.skeleton
    lpos = skel.offsets_m.copy()
    # the root height follows the character's legs; the rest are its bone offsets
    lpos[0] = m.lpos_m[0, 0] * (skel.offsets_m[0, 1] / m.skeleton.offsets_m[0, 1])
    return features.posture(skel, m.lrot[0], lpos, character.height_m)


def open_database(path: str | None) -> Database:
    if path:
        return dbfile.load(path)
    clips, height = sources.from_library()
    return build.build(clips, height)


def _run_search(args: argparse.Namespace) -> int:
    char = characters.library()[args.character]
    db = open_database(args.db)
    posture = pose_posture(char, args.pose)
    t0 = time.perf_counter()
    res = query.search(db, args.order, args.target, posture, char.height_m)
    out = res.to_dict(search_ms=(time.perf_counter() - t0) * 1e3)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        reach = "" if res.reachable else " OUT OF REACH"
        print(f"{res.clip} from frame {res.start_frame}: cost {res.cost:.3f} m "
              f"(d_q {res.d_q:.3f}, d_c {res.d_c:.3f}){reach}")  # fmt: skip
    return 0


def _configure_bench(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print the figures as JSON too")
    p.add_argument("--factors", default="1,10,100,1000", help="library sizes, comma-separated")
    p.add_argument("--queries", type=int, default=400)


def _run_bench(args: argparse.Namespace) -> int:
    from sparring.bench import search as bench_search

    clips, height = sources.from_library()
    s = bench_search.Settings(
        factors=tuple(int(f) for f in args.factors.split(",")), queries=args.queries
    )
    result = bench_search.run(clips, height, s, log=lambda m: print(m, file=sys.stderr))
    if args.json:
        print(json.dumps(result, indent=2))
    print(bench_search.table(result), file=sys.stderr if args.json else sys.stdout)
    return 0


COMMANDS = [
    Command(("db", "build"), "build the motion search database", _configure_build, _run_build),
    Command(
        ("search",),
        "find the best strike for an order and a target",
        _configure_search,
        _run_search,
    ),
    Command(("bench", "search"), "benchmark the motion search", _configure_bench, _run_bench),
]
