"""`sparring bench all`: every benchmark in one go -> bench/report/ (REPORT.md, PNGs, JSON).

``run_all`` runs the sections one after the other (the timed ones alone on the
machine; the untimed accuracy grid on ``Settings.workers`` processes), writes each
section's raw result as ``<section>.json`` the moment it is done, then ``render``
draws every plot and writes REPORT.md from those files only, so ``sparring bench
report`` can redraw a report without measuring anything, and no figure in it is
typed by hand. ``Settings.tiny()`` is the same pipeline on toy sizes (the test).
"""

from __future__ import annotations

import json
import logging
import os
import platform
import subprocess
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from sparring.bench import (
    accuracy,
    fighters,
    filmstrip,
    following,
    markdown,
    plots,
    serverlat,
    stats,
)
from sparring.bench import adapt as bench_adapt
from sparring.bench import latency as bench_latency
from sparring.bench import quality as bench_quality
from sparring.bench import search as bench_search
from sparring.bench import soak as bench_soak
from sparring.bench import spar as bench_spar
from sparring.server.search import sources
from sparring.server.search.clips import ORDERS

log = logging.getLogger(__name__)
DEFAULT_OUT = Path(__file__).resolve().parent / "report"


@dataclass(frozen=True)
class Settings:
    """How much of each benchmark to run (``full`` for the committed report)."""

    name: str = "full"
    search_factors: tuple[int, ...] = (1, 10, 100, 1000)
    search_queries: int = 400
    adapt_repeat: int = 200
    latency_seconds: float = 30.0
    latency_clients: int = 10
    jitter_clients: tuple[int, ...] = (1, 10, 20)
    jitter_seconds: float = 20.0
    fighter_counts: tuple[int, ...] = (1, 3, 10, 30, 50, 100, 300)
    fighter_seconds: float = 4.0
    orders: int = 30
    grid: accuracy.Grid = field(default_factory=accuracy.Grid)
    characters: tuple[str, ...] | None = None
    accuracy_orders: tuple[str, ...] = ORDERS
    workers: int = 2
    soak: bench_soak.Load = field(default_factory=bench_soak.Load)
    # issue 14's loads: its tick targets are for 100 viewers (and 300)
    soak_100: bench_soak.Load = field(default_factory=lambda: bench_soak.Load(viewers=100))
    soak_300: bench_soak.Load = field(default_factory=lambda: bench_soak.Load(viewers=300))
    spar: bench_spar.Settings = field(default_factory=bench_spar.Settings)
    following: following.Settings = field(default_factory=following.Settings)
    quality_characters: tuple[str, ...] | None = None  # None: every character

    @staticmethod
    def tiny() -> Settings:
        return Settings(
            name="tiny", search_factors=(1, 2), search_queries=12, adapt_repeat=8,
            latency_seconds=2.5, latency_clients=1, jitter_clients=(1,), jitter_seconds=1.5,
            fighter_counts=(1, 2), fighter_seconds=0.3, orders=2,
            grid=accuracy.Grid((1.0, 1.6), (0.4,), (0.0, 20.0)), characters=("kid", "giant"),
            accuracy_orders=("punch-left", "kick-right"), workers=2,
            soak=bench_soak.Load(seconds=1.0, viewers=2, slow=1, flood_pps=200.0, idle_s=0.5,
                                 warmup_s=0.5),
            soak_100=bench_soak.Load(seconds=1.0, viewers=3, slow=1, flood_pps=200.0,
                                     idle_s=0.5, warmup_s=0.5),
            soak_300=bench_soak.Load(seconds=1.0, viewers=4, slow=1, flood_pps=200.0,
                                     idle_s=0.5, warmup_s=0.5),
            spar=bench_spar.Settings(seconds=6.0, levels=(5,)),
            following=following.Settings(seconds=5.0, characters=("kid",)),
            quality_characters=("kid",),
        )  # fmt: skip


def _search(s: Settings) -> dict[str, Any]:
    clips, height = sources.from_library()
    cfg = bench_search.Settings(factors=s.search_factors, queries=s.search_queries,
                                exhaustive_queries=s.search_queries,
                                exhaustive_queries_large=min(60, s.search_queries))  # fmt: skip
    return bench_search.run(clips, height, cfg, log=log.info)


def _filmstrips(out: Path) -> dict[str, Any]:
    return {o: filmstrip.render(o, out / f"filmstrip_{o}.png") for o in ORDERS}


def sections(s: Settings, out: Path) -> dict[str, Callable[[], dict[str, Any]]]:
    """Section name -> the call that measures it (in running order)."""
    return {
        "search": lambda: _search(s),
        "adapt": lambda: bench_adapt.run(s.adapt_repeat),
        "latency": lambda: bench_latency.run(s.latency_seconds, s.latency_clients),
        "serverlat": lambda: serverlat.run(s.jitter_clients, s.jitter_seconds),
        "fighters": lambda: (
            fighters.tick_costs(s.fighter_counts, s.fighter_seconds)
            | {"locomotion": fighters.locomotion_costs(s.fighter_seconds)}
        ),
        "order_path": lambda: fighters.order_path(s.orders),
        "accuracy": lambda: accuracy.run(s.grid, s.characters, s.accuracy_orders, s.workers),
        "filmstrip": lambda: _filmstrips(out),
        "soak": lambda: _soak(s.soak),
        "soak_100": lambda: _soak(s.soak_100),
        "soak_300": lambda: _soak(s.soak_300),
        "spar": lambda: _spar(s.spar),
        "following": lambda: _following(s.following, out),
        "quality": lambda: _quality(s.quality_characters, out),
    }


def _soak(load: bench_soak.Load) -> dict[str, Any]:
    """``sparring bench soak`` (its own table in the report, as it prints it)."""
    r = bench_soak.run(load)
    return {"result": r, "table": bench_soak.table(r), "load": asdict(load)}


def _spar(settings: bench_spar.Settings) -> dict[str, Any]:
    """``sparring bench spar`` (its own lines in the report, as it prints them)."""
    r = bench_spar.run(settings)
    return {"result": r, "table": bench_spar.table(r)}


def _following(settings: following.Settings, out: Path) -> dict[str, Any]:
    """``sparring bench follow`` (its table as it prints it; its plots drawn meanwhile)."""
    r = following.run(settings, following.DEFAULT_MOCAP, out)
    return {"result": r, "table": following.table(r)}


def _quality(names: tuple[str, ...] | None, out: Path) -> dict[str, Any]:
    """Issue 11's grid as a body (its table as ``quality.table`` prints it)."""
    r = bench_quality.run(following.DEFAULT_MOCAP, out, names)
    return {"result": r, "table": bench_quality.table(r)}


def _git(*args: str) -> str:
    try:
        done = subprocess.run(["git", *args], capture_output=True, text=True, check=True,
                              cwd=Path(__file__).resolve().parent)  # fmt: skip
        return done.stdout.rstrip("\n")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _meta(s: Settings) -> dict[str, Any]:
    dirty = [ln[3:] for ln in _git("status", "--porcelain", "--untracked-files=no").splitlines()]
    return {
        "settings": asdict(s), "machine": stats.machine() | {"os": platform.platform()},
        "commit": _git("rev-parse", "HEAD"), "commit_subject": _git("log", "-1", "--format=%s"),
        "modified_files": dirty, "load_average_start": list(os.getloadavg()),
        "started": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
    }  # fmt: skip


def write_json(path: Path, doc: dict[str, Any]) -> None:
    """Indented, except the sample-heavy files (kept compact: they are committed)."""
    indent = None if path.stem in ("accuracy", "serverlat") else 1
    path.write_text(json.dumps(doc, indent=indent, default=float) + "\n", encoding="utf-8")


def run_all(s: Settings, out: Path = DEFAULT_OUT) -> Path:
    """Measure every section, write its JSON, then render. Returns REPORT.md's path."""
    out.mkdir(parents=True, exist_ok=True)
    meta = _meta(s)
    t_all = time.perf_counter()
    durations: dict[str, float] = {}
    for name, measure in sections(s, out).items():
        log.warning("bench %s ...", name)
        t0 = time.perf_counter()
        write_json(out / f"{name}.json", measure())
        durations[name] = time.perf_counter() - t0
        log.warning("bench %s done in %.1f s", name, durations[name])
    meta |= {"durations_s": durations, "total_s": time.perf_counter() - t_all,
             "load_average_end": list(os.getloadavg())}  # fmt: skip
    write_json(out / "meta.json", meta)
    return render(out)


def load(out: Path) -> dict[str, dict[str, Any]]:
    """Every section's raw JSON in ``out`` (plus meta)."""
    names = [*sections(Settings(), out), "meta"]
    found = [n for n in names if (out / f"{n}.json").exists()]  # older reports lack some
    return {n: json.loads((out / f"{n}.json").read_text(encoding="utf-8")) for n in found}


def draw(r: dict[str, dict[str, Any]], out: Path) -> dict[str, str]:
    """Every plot (PNG file names by role); the filmstrips are drawn while measuring."""
    acc = r["accuracy"]
    pngs = {
        "search": plots.search_scaling(r["search"], out / "search_scaling.png"),
        "adapt": plots.adapt_vs_paper(r["adapt"], out / "adapt_vs_paper.png"),
        "variants": plots.variants(acc, out / "accuracy_variants.png"),
        "latency": plots.latency_cdfs(r["serverlat"], out / "latency_cdf.png"),
        "jitter": plots.jitter(r["serverlat"], out / "tick_jitter.png"),
        "fighters": plots.fighters(r["fighters"], out / "fighters_per_tick.png"),
    }
    for name in dict.fromkeys(c["character"] for c in acc["cells"]):
        cells = [c for c in acc["cells"] if c["character"] == name]
        pngs[f"heat:{name}"] = plots.accuracy_heatmap(
            cells, acc["grid"], out / f"accuracy_{name}.png"
        )
    return pngs


def render(out: Path = DEFAULT_OUT) -> Path:
    """Plots and REPORT.md from the JSON files in ``out`` (no measuring)."""
    r = load(out)
    pngs = draw(r, out)
    path = out / "REPORT.md"
    path.write_text(markdown.report(r, pngs), encoding="utf-8")
    return path
