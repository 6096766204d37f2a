"""`sparring strike` (search + adaptation, offline) and `sparring bench adapt`."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable

import numpy as np

from sparring.server.adapt import offline
from sparring.server.cli import Command
from sparring.server.motion import bvh, bvh_write, characters, kinematics
from sparring.server.quality import contacts, figures, targets
from sparring.server.search import commands as search_commands
from sparring.server.search import dbfile, query
from sparring.server.search.clips import ORDERS
from sparring.server.search.database import Database


def _configure_strike(p: argparse.ArgumentParser) -> None:
    p.add_argument("--order", required=True, choices=ORDERS)
    p.add_argument(
        "--target",
        required=True,
        type=search_commands._target,
        help="X,Y,Z metres, world (fighter at the origin facing +Z)",
    )
    p.add_argument("--character", default=characters.DEFAULT_CHARACTER)
    p.add_argument("--db", help="database file (default: the built-in library, in memory)")
    p.add_argument(
        "--motions",
        help="the folder the --db was built from, checked against the clips it holds "
        "(default: use them as held)",
    )
    p.add_argument("--out", required=True, help="BVH file to write (metres, Y up)")
    p.add_argument("--json", action="store_true", help="print JSON")


def database(
    path: str | None, motions: str | None
) -> tuple[Database, Callable[[str], offline.Clip]]:
    """The database and a clip loader: the file's own clips, or the built-in library's."""
    if path is None:
        if motions is not None:
            raise ValueError("--motions needs --db (the built-in library has its own clips)")
        return search_commands.open_database(None), lambda name: offline.load_clip(name, None)
    loaded = dbfile.load_with_clips(path, motions)
    return loaded.db, lambda name: offline.supported_clip(
        loaded.motions[name], loaded.support_joints[name]
    )


def strike(
    db: Database,
    order: str,
    target_m: np.ndarray,
    char: characters.Character,
    load_clip: Callable[[str], offline.Clip],
) -> tuple[query.SearchResult, offline.Result, float]:
    """What ``sparring strike`` plays: search ``db`` from the guard, align the clip
    (``load_clip``, see ``database``), ``offline.run``; and the search's seconds."""
    posture = search_commands.pose_posture(char, offline.GUARD)
    t0 = time.perf_counter()
    res = query.search(db, order, target_m, posture, char.height_m)
    search_s = time.perf_counter() - t0
    clip = load_clip(res.clip).moved(res.align_yaw_rad, np.asarray(res.align_translation_m))
    out = offline.run(clip, res.start_frame, res.contact_frame, order, target_m, char)
    return res, out, search_s


#: The support foot's floor points (heel, ball), left then right.
SUPPORT = (("LeftFoot", "LeftToeBase"), ("RightFoot", "RightToeBase"))


def support_skating_m(out: offline.Result, gpos_m: np.ndarray, foot: tuple[int, int]) -> float:
    """The support foot's worst horizontal travel while held: over d(t)'s window, run by
    run of the contacts the pipeline held it in (``Strike.planted``: a step the capture
    takes on it is a step), each frame's step that of its stiller point (``foot``: heel,
    ball joint indices), as ``quality.contacts`` measures skating."""
    first, last = out.strike.window
    held = out.strike.planted[first : last + 1, out.support].astype(np.int8)
    path = gpos_m[offline.LEAD_FRAMES + first : offline.LEAD_FRAMES + last + 1, list(foot)]
    step = contacts.steps_m(path).min(axis=-1)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], held, [0]))))
    runs = [step[a : b - 1].sum() for a, b in zip(edges[::2], edges[1::2], strict=True)]
    return float(max(runs, default=0.0))


def strike_quality(
    out: offline.Result, order: str, target_m: np.ndarray, char: characters.Character
) -> tuple[dict[str, float], figures.Quality]:
    """Issue 11's figures of a produced strike (``quality.targets.BOUNDS``), measured from
    its BVH text alone as any tool would read it, and the whole ``Quality``."""
    m = bvh.parse(bvh_write.dumps(out.motion))
    gpos = kinematics.positions(m)
    q = figures.measure_motion(m)
    hit = gpos[out.contact_frame, m.skeleton.index(char.strike_joint(order))]
    foot = (m.skeleton.index(SUPPORT[out.support][0]), m.skeleton.index(SUPPORT[out.support][1]))
    values = targets.values_of(q) | {
        "support_skating_m": support_skating_m(out, gpos, foot),
        "hit_m": float(np.linalg.norm(hit - target_m)) if out.strike.reachable else float("inf"),
    }
    return values, q


def strike_report(args: argparse.Namespace) -> dict[str, object]:
    """Run the pipeline for the parsed arguments, write the BVH, return the report."""
    char = characters.library()[args.character]
    db, load_clip = database(args.db, args.motions)
    res, out, search_s = strike(db, args.order, args.target, char, load_clip)
    bvh_write.write(args.out, out.motion)
    values, _ = strike_quality(out, args.order, np.asarray(args.target), char)
    joint = char.strike_joint(args.order)
    m = out.motion
    _, gpos = kinematics.forward(m.skeleton, m.lrot[out.contact_frame], m.lpos_m[out.contact_frame])
    hit = gpos[m.skeleton.index(joint)]
    support = ("LeftToeBase", "RightToeBase")[out.support]
    return {
        "clip": res.clip,
        "character": char.name,
        "effector_joint": joint,
        "support_joint": support,
        "contact_frame": out.contact_frame,
        "effector_at_contact_m": [round(float(v), 6) for v in hit],
        "target_m": [float(v) for v in args.target],
        "error_m": round(float(np.linalg.norm(hit - args.target)), 6),
        "reachable": bool(out.strike.reachable),
        "search_ms": round(search_s * 1e3, 3),
        # adaptation alone (scale, feet, constraint solve), not loading, guard or blending
        "adapt_us_per_frame": round(out.adapt_s * 1e6 / max(out.strike.lrot.shape[0], 1), 1),
        # the written motion as a body: issue 11's figures, and the targets it misses
        "quality": {k: round(v, 6) for k, v in values.items()},
        "misses": targets.misses(values),
    }


def _run_strike(args: argparse.Namespace) -> int:
    report = strike_report(args)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        reach = "" if report["reachable"] else " (out of reach: closest pose)"
        print(
            f"{report['clip']} on {report['character']}: error {report['error_m']} m "
            f"at frame {report['contact_frame']}{reach} -> {args.out}"
        )
        misses = report["misses"]
        assert isinstance(misses, list)
        said = "misses " + "; ".join(misses) if misses else "every target met"
        print(f"motion quality: {said}")
    return 0


def _configure_bench(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.add_argument("--repeat", type=int, default=200, help="timed calls per figure")


def _run_bench(args: argparse.Namespace) -> int:
    from sparring.bench import adapt as bench_adapt

    result = bench_adapt.run(args.repeat)
    print(json.dumps(result, indent=2) if args.json else bench_adapt.table(result))
    sys.stdout.flush()
    return 0


COMMANDS = [
    Command(
        ("strike",),
        "search and adapt a strike offline, write the BVH",
        _configure_strike,
        _run_strike,
    ),
    Command(("bench", "adapt"), "benchmark the motion adaptation", _configure_bench, _run_bench),
]
