"""`make bench`'s motion-quality section (issue 11): every strike of the grid, as a body.

Every character x every order x a grid of comfortable targets (``targets``: head-high,
chest-high and a body strike), on the built-in library and on databases built from
../shared/mocap/accad-male2 and ../shared/mocap/bandai-namco-1 (``--mirror``), as
`sparring strike` produces them, each written as BVH text and measured from that text
alone (``server.quality``). Beside them: the source clips themselves (every clip of the
kinds the database strikes with), and, for the built-in library, the naive retarget (the
chosen clip's joint angles and root path copied onto the character, aligned as searched).
The worst case of each database (most targets missed, then fastest joint) gets a filmstrip
around its contact.
``tests/quality/test_pipeline_quality`` asserts the same targets on the same grid.
"""

from __future__ import annotations

import itertools
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import NDArray

from sparring.bench.filmstrip import draw_bones
from sparring.server import cli
from sparring.server.adapt import commands as adapt_commands
from sparring.server.adapt import fallback, offline
from sparring.server.library import catalog
from sparring.server.motion import characters, kinematics, quat
from sparring.server.motion.motion import Motion
from sparring.server.quality import figures
from sparring.server.quality import targets as quality_targets
from sparring.server.search import query
from sparring.server.search.database import Database

F64 = NDArray[np.float64]
ORDERS = ("kick-left", "kick-right", "punch-left", "punch-right")
#: Databases: None for the built-in library, else a capture folder and its `db build` flags.
DATABASES: dict[str, tuple[str, list[str]] | None] = {
    "library": None,
    "accad": ("accad-male2", []),
    "bandai": ("bandai-namco-1", ["--mirror"]),  # Bandai's only kick is a right one
}
#: Issue 11's targets: figure -> (bound, at least), as the tests assert them.
TARGETS = quality_targets.BOUNDS
Loader = Callable[[str], offline.Clip]


def targets(order: str, height_m: float) -> list[F64]:
    """Comfortable targets for a fighter ``height_m`` tall at the origin facing +Z:
    a head-high, a chest-high and a body strike, on the striking side or centred."""
    s, side = height_m / 1.75, (1.0 if order.endswith("left") else -1.0)
    if order.startswith("punch"):
        rows = [(0.12 * side, 1.35, 0.5), (0.0, 1.2, 0.55), (0.08 * side, 1.05, 0.5)]
    else:
        rows = [(0.15 * side, 1.0, 0.65), (0.1 * side, 0.7, 0.7), (0.1 * side, 0.55, 0.7)]
    return [np.array(r) * s for r in rows]


def strike_row(db: Database, load: Loader, ch: characters.Character, order: str, t: F64
               ) -> tuple[dict[str, Any], Motion | None, query.SearchResult | None]:  # fmt: skip
    """One strike as `sparring strike` plays it (``adapt.commands.strike``: the search's
    best clip, or the next while one misses a target): its figures (from its BVH text),
    the clips passed over, the motion and the search's choice; a refused strike's row has
    its reason, and no motion."""
    case = {"character": ch.name, "order": order, "target_m": np.round(t, 3).tolist()}
    try:
        made = adapt_commands.strike(db, order, t, ch, load)
    except fallback.RefusedError as refused:
        return case | {"refused": str(refused), "rejected": [r.to_dict() for r in
                                                             refused.rejected]}, None, None
    row = made.values | case | {
        "clip": made.search.clip, "contact_frame": made.out.contact_frame,
        "rejected": [r.to_dict() for r in made.rejected],
    }  # fmt: skip
    return row, made.out.motion, made.search


def first_missed(row: dict[str, Any]) -> list[str]:
    """The targets the search's first choice missed (figure names, from the fallback's
    ``"figure value (bound)"`` texts): none when it was played."""
    rejected = row.get("rejected") or [{"misses": []}]
    return [m.split(" ")[0] for m in rejected[0]["misses"]]


def naive_row(ch: characters.Character, res: query.SearchResult) -> dict[str, Any]:
    """The built-in clip the search chose (``res``), its joint angles and root path copied
    onto the character and aligned as searched: what retargeting without adaptation plays."""
    src = catalog.load_motion(res.clip)
    lpos = np.broadcast_to(ch.skeleton.offsets_m, src.lpos_m.shape).copy()
    q = quat.yaw_rotation(np.float64(res.align_yaw_rad))
    lpos[:, 0] = quat.apply(q, src.lpos_m[:, 0]) + np.asarray(res.align_translation_m) * [1, 0, 1]
    lrot = src.lrot.copy()
    lrot[:, 0] = quat.mul(q, src.lrot[:, 0])
    m = Motion(ch.skeleton, lrot, lpos, src.frame_time_s)
    return quality_targets.values_of(figures.measure_motion(m)) | {"character": ch.name,
                                                                   "clip": res.clip}  # fmt: skip


def _database(name: str, mocap: Path, tmp: Path) -> tuple[Database, Loader, Path | None]:
    spec = DATABASES[name]
    if spec is None:
        db, load = adapt_commands.database(None, None)
        return db, load, None
    folder, flags = spec
    path = tmp / f"{name}.npz"
    if cli.main(["db", "build", str(mocap / folder), *flags, "--out", str(path)]) != 0:
        raise RuntimeError(f"db build {folder} failed")
    db, load = adapt_commands.database(str(path), None)
    return db, load, mocap / folder


def source_rows(db: Database, folder: Path | None) -> list[dict[str, Any]]:
    """The figures of the database's strike clips as captured (or authored), their own
    files (a mirrored copy is its source's mirror: the same figures)."""
    names = sorted({c.name.split("~")[0] for c in db.clips if c.kind in ("punch", "kick")})
    rows = []
    for name in names:
        m = catalog.load_motion(name) if folder is None else figures.read(folder / f"{name}.bvh")
        rows.append(quality_targets.values_of(figures.measure_motion(m)) | {"clip": name})
    return rows


def worst(rows: list[dict[str, Any]]) -> dict[str, float]:
    """Per figure of ``TARGETS`` (and the skating p99), the worst over ``rows``."""
    out = {}
    for k, (_, at_least) in TARGETS.items():
        vals = [r[k] for r in rows if k in r]
        if vals:
            out[k] = float(min(vals) if at_least else max(vals))
    if rows and "skating_p99_m" in rows[0]:
        out["skating_p99_m"] = float(max(r["skating_p99_m"] for r in rows))
    return out


def missed(row: dict[str, Any]) -> list[str]:
    """The targets of ``TARGETS`` one row misses (figure names)."""
    return [k for k in TARGETS if k in row and not quality_targets.met(k, row[k])]


def run(mocap: Path, out: Path, names: tuple[str, ...] | None = None) -> dict[str, Any]:
    """The grid on every database; per database and character the worst figures of the
    adapted strikes, beside the naive retarget (library) and the source clips; a filmstrip
    of each database's worst strike (``quality_<db>.png`` in ``out``)."""
    chars = [c for n, c in characters.library().items() if names is None or n in names]
    result: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in DATABASES:
            db, load, folder = _database(name, mocap, Path(tmp))
            rows, naive, refused, bad = [], [], [], None
            for ch, order in itertools.product(chars, ORDERS):
                for t in targets(order, ch.height_m):
                    row, m, res = strike_row(db, load, ch, order, t)
                    if m is None or res is None:
                        refused.append(row)
                        continue
                    rows.append(row)
                    if folder is None:  # the built-in library: its clips are ours to copy
                        naive.append(naive_row(ch, res))
                    key = (len(missed(row)), row["peak_joint_speed_m_s"])
                    if bad is None or key > bad[0]:
                        bad = (key, row, m)
            assert bad is not None
            result[name] = {
                "characters": {c.name: worst([r for r in rows if r["character"] == c.name])
                               for c in chars},
                "missing": {k: sum(k in missed(r) for r in rows) for k in TARGETS},
                # what the fallback saved: the search's first choices missing each target
                "first_missing": {k: sum(k in first_missed(r) for r in rows + refused)
                                  for k in TARGETS},
                "strikes": len(rows) + len(refused),
                "fallbacks": sum(bool(r["rejected"]) for r in rows),
                "refused": refused,
                "naive": worst(naive) if naive else None,
                "source": worst(source_rows(db, folder)),
                "worst_case": bad[1] | {"missed": missed(bad[1])},
            }  # fmt: skip
            filmstrip(bad[2], bad[1], out / f"quality_{name}.png")
    return result


def filmstrip(m: Motion, row: dict[str, Any], path: Path, n: int = 9) -> None:
    """Side and front views of ``m``, ``n`` frames from 0.5 s before its contact to 0.5 s
    after, each titled with its fastest joint's speed."""
    g = kinematics.positions(m)
    v = figures.speeds_m_s(g, m.frame_time_s).max(axis=1)
    c, half = int(row["contact_frame"]), round(0.5 / m.frame_time_s)
    frames = np.clip(np.linspace(c - half, c + half, n).round().astype(int), 0, len(g) - 1)
    fig, axes = plt.subplots(2, n, figsize=(2.0 * n, 6.0), sharey=True, squeeze=False)
    for r, plane in enumerate(((2, 1), (0, 1))):
        for ax, f in zip(axes[r], frames, strict=True):
            draw_bones(ax, g[f], m.skeleton.parents, m.skeleton.names, plane)
            ax.plot(*np.asarray(row["target_m"])[list(plane)], "*", color="red", ms=12, mec="black")
            ax.axhline(0.0, color="gray", lw=0.8)
            ax.set_aspect("equal")
            label = "contact" if f == c else f"{(f - c) * m.frame_time_s * 1e3:+.0f} ms"
            ax.set_title(f"{label}, {v[f]:.1f} m/s", fontsize=8)
    miss = ", ".join(missed(row)) or "none"
    fig.suptitle(f"{row['character']} {row['order']} {row['target_m']} {row['clip']}; "
                 f"missed: {miss} (side, then front)", fontsize=10)  # fmt: skip
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def table(result: dict[str, Any]) -> str:
    """A text table: per database, each character's worst, the naive retarget and the
    source clips; then the strikes missing each target."""
    cols = [("pelvis", "pelvis_ratio", 1, ""), ("lowest", "lowest_joint_m", 100, "cm"),
            ("heel", "lowest_heel_m", 100, "cm"), ("support", "support_skating_m", 100, "cm"),
            ("skate", "worst_skating_m", 100, "cm"), ("peak", "peak_joint_speed_m_s", 1, "m/s"),
            ("root", "root_speed_m_s", 1, "m/s"), ("flips", "flips", 1, ""),
            ("hit", "hit_m", 100, "cm")]  # fmt: skip
    head = f"{'database':9s}{'rows':10s}" + "".join(f"{c[0]:>10s}" for c in cols)
    lines = [head]
    for db, d in result.items():
        rows = [(n, w) for n, w in d["characters"].items()]
        rows += [("naive", d["naive"])] if d["naive"] else []
        rows += [("source", d["source"])]
        for label, w in rows:
            cells = "".join(f"{w[k] * k_mul:>7.2f}{u:>3s}" if k in w else f"{'-':>10s}"
                            for _, k, k_mul, u in cols)  # fmt: skip
            lines.append(f"{db:9s}{label:10s}{cells}")
        miss = ", ".join(f"{k} {v}" for k, v in d["missing"].items() if v) or "none"
        first = ", ".join(f"{k} {v}" for k, v in d["first_missing"].items() if v) or "none"
        played = d["strikes"] - len(d["refused"])
        lines.append(f"{'':9s}of {d['strikes']} strikes: {played} played "
                     f"({d['fallbacks']} on a fallback clip), {len(d['refused'])} refused")
        lines.append(f"{'':9s}search's first choice missing a target: {first}")
        lines.append(f"{'':9s}played strikes missing a target: {miss}")
        for r in d["refused"]:
            lines.append(f"{'':9s}refused {r['character']} {r['order']} {r['target_m']}: "
                         f"{r['refused']}")
    bounds = ", ".join(f"{k} {'>=' if a else '<='} {b}" for k, (b, a) in TARGETS.items())
    return "\n".join([*lines, f"targets (issue 11): {bounds}"])
