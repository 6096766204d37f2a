"""`sparring quality FILE.bvh...`: the motion-quality figures of BVH files."""

from __future__ import annotations

import argparse
import json

from sparring.server.cli import Command
from sparring.server.quality import figures


def _configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", nargs="+", help="BVH files (any rig a joint map fits)")
    p.add_argument("--scale", type=float, help="metres per file unit (default: guessed)")
    p.add_argument("--json", action="store_true", help="print JSON, one object per file")


def line(name: str, q: figures.Quality) -> str:
    """One readable line of figures."""
    flips = ",".join(f"{k}x{v}" for k, v in q.flips.items()) or "none"
    return (
        f"{name}: pelvis {q.pelvis_ratio:.2f} of standing, lowest {q.lowest_joint} "
        f"{q.lowest_joint_m * 100:+.1f} cm, heel {q.lowest_heel_m * 100:+.1f} cm, "
        f"skating {q.worst_skating_m * 100:.1f} cm, "
        f"peak {q.fastest_joint} {q.peak_joint_speed_m_s:.1f} m/s, root "
        f"{q.root_speed_m_s:.1f} m/s, bones {q.bone_change_m * 1000:.2f} mm, flips {flips}"
    )


def _run(args: argparse.Namespace) -> int:
    results = {f: figures.measure_motion(figures.read(f, args.scale)) for f in args.files}
    if args.json:
        print(json.dumps({f: q.to_dict() for f, q in results.items()}, indent=2))
    else:
        for f, q in results.items():
            print(line(f, q))
    return 0


COMMANDS = [Command(("quality",), "motion-quality figures of BVH files", _configure, _run)]
