"""`sparring bench search`: clustered vs exhaustive motion search, 1x to 1000x library.

One run measures, per library size, p50/p99 query time of the clustered and the
exhaustive search, the speed-up, and the optimality gap (share of queries whose
clustered cost is within 5 % of the exhaustive optimum). Queries: random current
postures drawn from the library's start poses, random targets in the reach zone (a
point of a random strike's hit path of the ordered limb, seen from that strike's start
pose, jittered by 5 cm), orders in turn, the default character. The exhaustive search
is timed on fewer queries at large sizes (it is the slow reference). Also: the share
of clustered answers its bound proved optimal, and the query-side cost of q_r itself
(``features.posture``: forward kinematics, the adaptation representation, the drawing
on the canonical body), which the planner pays once per order outside the search.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sparring.bench import search_synth, stats
from sparring.server.search import build, features, query
from sparring.server.search.clips import ORDERS, ClipFeatures
from sparring.server.search.database import Database

PAPER_S = 0.28
TARGETS = {"p99_ms_1x": 1.0, "p99_ms_1000x": 10.0, "within_5pc_1000x": 0.95}


@dataclass(frozen=True)
class Settings:
    factors: tuple[int, ...] = (1, 10, 100, 1000)
    queries: int = 400
    exhaustive_queries: int = 400
    exhaustive_queries_large: int = 200
    character_height_m: float = 1.80
    seed: int = 0


@dataclass(frozen=True)
class Query:
    order: str
    target_m: NDArray[np.float64]
    posture: NDArray[np.float64]


def make_queries(db: Database, n: int, character_height_m: float, seed: int) -> list[Query]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        o = i % len(ORDERS)
        rows = db.order_poses[o]
        r = int(rows[rng.integers(len(rows))])
        clip = int(db.pose_clip[r])
        valid = int((db.hit_path_m[clip, :, 0] < build.FAR_M / 2).sum())
        k = int(rng.integers(int(db.pose_frame[r] - db.clip_first[clip]), valid))
        local = features.in_root_frame(
            db.hit_path_m[clip, k : k + 1].astype(np.float64), db.pose_root[r]
        )[0]
        target = (local + rng.normal(0.0, 0.05, 3)) * character_height_m / db.actor_height_m
        posture = db.poses[int(rng.integers(db.n_poses))].astype(np.float64)
        out.append(Query(ORDERS[o], target, posture))
    return out


def _timed(
    fn: Callable[[Query], query.SearchResult], qs: Sequence[Query]
) -> tuple[np.ndarray, list[float]]:
    times, costs = np.empty(len(qs)), []
    for i, q in enumerate(qs):
        t0 = time.perf_counter()
        costs.append(fn(q).cost)
        times[i] = time.perf_counter() - t0
    return times, costs


def measure(db: Database, s: Settings, n_exhaustive: int) -> dict[str, Any]:
    qs = make_queries(db, s.queries, s.character_height_m, s.seed)
    h = s.character_height_m
    for q in qs[:3]:  # warm-up: caches, BLAS threads
        query.search(db, q.order, q.target_m, q.posture, h)
    proven: list[bool] = []

    def clustered(q: Query) -> query.SearchResult:
        r = query.search(db, q.order, q.target_m, q.posture, h)
        proven.append(r.proven)
        return r

    t_c, c_c = _timed(clustered, qs)
    sub = qs[:n_exhaustive]
    t_e, c_e = _timed(lambda q: query.search_exhaustive(db, q.order, q.target_m, q.posture, h), sub)
    gap = np.array(c_c[: len(sub)]) / np.maximum(np.array(c_e), 1e-12) - 1.0
    return {
        "clips": len(db.clips), "poses": db.n_poses, "clusters": db.n_clusters,
        "clustered": stats.summary(t_c, "ms"), "exhaustive": stats.summary(t_e, "ms"),
        "speedup_p50": float(np.median(t_e) / np.median(t_c)),
        "within_5pc": float(np.mean(gap <= 0.05 + 1e-9)), "gap_p50": float(np.median(gap)),
        "gap_max": float(gap.max()), "proven": float(np.mean(proven)),
    }  # fmt: skip


def posture_timing(n: int = 200) -> dict[str, float]:
    """Time of ``features.posture`` for the guard's frames on the default character."""
    from sparring.server.library import catalog
    from sparring.server.motion import characters

    char = characters.library()[characters.DEFAULT_CHARACTER]
    m = catalog.load_motion("guard")
    lpos = np.broadcast_to(char.skeleton.offsets_m, m.lpos_m.shape).copy()
    lpos[:, 0] = m.lpos_m[:, 0]
    times = np.empty(n)
    for i in range(n):
        f = i % m.n_frames
        t0 = time.perf_counter()
        features.posture(char.skeleton, m.lrot[f], lpos[f], char.height_m)
        times[i] = time.perf_counter() - t0
    return stats.summary(times, "ms")


def run(base: Sequence[ClipFeatures], actor_height_m: float, s: Settings = Settings(),
        log: Callable[[str], None] | None = None) -> dict[str, Any]:  # fmt: skip
    """Every figure of the benchmark, as a JSON-ready dict."""
    t_run = time.perf_counter()
    sizes: dict[str, Any] = {}
    for f in s.factors:
        t0 = time.perf_counter()
        lib = search_synth.library(base, f, seed=s.seed)
        t1 = time.perf_counter()
        db = build.build(lib, actor_height_m)
        t2 = time.perf_counter()
        n_ex = s.exhaustive_queries if f < 100 else s.exhaustive_queries_large
        sizes[f"{f}x"] = {"generate_s": t1 - t0, "build_s": t2 - t1, **measure(db, s, n_ex)}
        if log:
            log(f"{f}x done in {time.perf_counter() - t0:.1f} s")
    return {
        "benchmark": "search", "paper_s": PAPER_S, "targets": TARGETS, "sizes": sizes,
        "posture": posture_timing(),
        "baseline": stats.summary(stats.baseline_s(), "ms"), "machine": stats.machine(),
        "total_s": time.perf_counter() - t_run,
    }  # fmt: skip


def table(result: dict[str, Any]) -> str:
    """The figures as a text table, beside the paper's 0.28 s."""
    head = (
        f"{'library':>8} {'poses':>8} {'clust p50':>10} {'p99 ms':>8} {'exh p50':>9} {'p99 ms':>8} "
    )
    head += f"{'speed-up':>8} {'<=5%':>6} {'proven':>6} {'build s':>8}"
    lines = [head]
    for name, r in result["sizes"].items():
        c, e = r["clustered"], r["exhaustive"]
        lines.append(
            f"{name:>8} {r['poses']:>8} {c['p50_ms']:>10.3f} {c['p99_ms']:>8.3f} "
            f"{e['p50_ms']:>9.3f} {e['p99_ms']:>8.3f} {r['speedup_p50']:>8.1f} "
            f"{r['within_5pc']:>6.1%} {r.get('proven', 1.0):>6.1%} {r['build_s']:>8.1f}"
        )
    if "posture" in result:
        p = result["posture"]
        lines.append(f"q_r (features.posture, once per order): p50 {p['p50_ms']:.3f} ms, "
                     f"p99 {p['p99_ms']:.3f} ms")  # fmt: skip
    lines.append(f"paper (Pentium 4, 16 clips): {result['paper_s'] * 1e3:.0f} ms per search; "
                 f"run took {result['total_s']:.0f} s")  # fmt: skip
    return "\n".join(lines)
