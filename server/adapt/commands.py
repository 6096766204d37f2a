"""`sparring strike` (search + adaptation, offline) and `sparring bench adapt`."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sparring.server.adapt import fallback, offline
from sparring.server.cli import Command
from sparring.server.motion import bvh, bvh_write, characters, joint_map, kinematics
from sparring.server.quality import figures
from sparring.server.quality import roles as rl
from sparring.server.quality import strike as quality_strike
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


@dataclass(frozen=True, eq=False)
class Produced:
    """A strike ``sparring strike`` plays: the search's answer for the clip played, the
    whole output, the seconds of every search run, issue 11's figures of the output
    (``quality.strike.values``) and its ``Quality``, and the clips passed over first."""

    search: query.SearchResult
    out: offline.Result
    search_s: float
    values: dict[str, float]
    quality: figures.Quality
    rejected: tuple[fallback.Rejected, ...]


def strike(
    db: Database,
    order: str,
    target_m: np.ndarray,
    char: characters.Character,
    load_clip: Callable[[str], offline.Clip],
) -> Produced:
    """What ``sparring strike`` plays: search ``db`` from the guard, align the clip
    (``load_clip``, see ``database``), ``offline.run``, judge it; the next clip while one
    misses a target (``fallback``). Raises ``fallback.RefusedError`` when none meets them."""
    posture = search_commands.pose_posture(char, offline.GUARD)
    spent = [0.0]

    def attempt(exclude: frozenset[int]) -> fallback.Attempt[Produced]:
        t0 = time.perf_counter()
        res = query.search(db, order, target_m, posture, char.height_m, exclude=exclude)
        spent[0] += time.perf_counter() - t0
        clip = load_clip(res.clip).moved(res.align_yaw_rad, np.asarray(res.align_translation_m))
        out = offline.run(clip, res.start_frame, res.contact_frame, order, target_m, char)
        values, q = strike_quality(out, order, target_m, char)
        made = Produced(res, out, 0.0, values, q, ())
        misses = quality_strike.misses(values, bool(out.strike.reachable))
        return fallback.Attempt(res.clip_index, res.clip, made, misses)

    chosen, rejected = fallback.first_believable(order, len(query.clips_of(db, order)), attempt)
    return dataclasses.replace(chosen.result, search_s=spent[0], rejected=rejected)


def strike_quality(
    out: offline.Result, order: str, target_m: np.ndarray, char: characters.Character
) -> tuple[dict[str, float], figures.Quality]:
    """Issue 11's figures of a produced strike (``quality.targets.BOUNDS``), measured from
    its BVH text alone as any tool would read it, and the whole ``Quality``. The support
    foot is judged over the runs the pipeline held it in (``Strike.planted`` over d(t)'s
    window: a step the capture takes on it is a step)."""
    m = bvh.parse(bvh_write.dumps(out.motion))
    strike_held = out.strike.held_support(out.support)
    held = np.zeros(m.lrot.shape[0], bool)
    held[offline.LEAD_FRAMES : offline.LEAD_FRAMES + len(strike_held)] = strike_held
    facts = quality_strike.Facts(
        out.support, held, m.skeleton.index(char.strike_joint(order)), out.contact_frame,
        np.asarray(target_m, dtype=np.float64), bool(out.strike.reachable),
    )  # fmt: skip
    roles = rl.from_joint_map(joint_map.detect(m.skeleton))
    return quality_strike.values(m, roles, facts)


def strike_report(args: argparse.Namespace) -> dict[str, object]:
    """Run the pipeline for the parsed arguments, write the BVH, return the report; a
    refused strike writes nothing and reports the clips tried and why."""
    char = characters.library()[args.character]
    db, load_clip = database(args.db, args.motions)
    try:
        made = strike(db, args.order, args.target, char, load_clip)
    except fallback.RefusedError as refused:
        return {
            "refused": True, "character": char.name, "order": args.order,
            "target_m": [float(v) for v in args.target], "reason": str(refused),
            "rejected": [r.to_dict() for r in refused.rejected],
        }  # fmt: skip
    out, joint = made.out, char.strike_joint(args.order)
    bvh_write.write(args.out, out.motion)
    hit = kinematics.positions(out.motion)[out.contact_frame, out.motion.skeleton.index(joint)]
    return {
        "refused": False,
        "clip": made.search.clip,
        "character": char.name,
        "effector_joint": joint,
        "support_joint": ("LeftToeBase", "RightToeBase")[out.support],
        "contact_frame": out.contact_frame,
        "effector_at_contact_m": [round(float(v), 6) for v in hit],
        "target_m": [float(v) for v in args.target],
        "error_m": round(float(np.linalg.norm(hit - args.target)), 6),
        "reachable": bool(out.strike.reachable),
        "search_ms": round(made.search_s * 1e3, 3),
        # adaptation alone (scale, feet, constraint solve), not loading, guard or blending
        "adapt_us_per_frame": round(out.adapt_s * 1e6 / max(out.strike.lrot.shape[0], 1), 1),
        # the written motion as a body: issue 11's figures, and the targets it misses
        "quality": {k: round(v, 6) for k, v in made.values.items()},
        "misses": quality_strike.misses(made.values, bool(out.strike.reachable)),
        # the search's better-ranked clips whose strike missed a target, in order
        "rejected": [r.to_dict() for r in made.rejected],
    }


def _run_strike(args: argparse.Namespace) -> int:
    report = strike_report(args)
    if args.json:
        print(json.dumps(report, indent=2))
    if report["refused"]:
        if not args.json:
            print(f"refused: {report['reason']}", file=sys.stderr)
        return 1
    if not args.json:
        reach = "" if report["reachable"] else " (out of reach: closest pose)"
        print(
            f"{report['clip']} on {report['character']}: error {report['error_m']} m "
            f"at frame {report['contact_frame']}{reach} -> {args.out}"
        )
        rejected = report["rejected"]
        assert isinstance(rejected, list)
        for r in rejected:
            print(f"passed over {r['clip']}: misses {'; '.join(r['misses'])}")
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
