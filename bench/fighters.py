"""The world tick without sockets: fighters per tick at 60 Hz, and the order path.

``tick_costs``: a ``World`` with n fighters (the built-in characters in turn) facing a
head that wanders on a circle, so fighters step and turn; every ``order_every_s`` one
fighter in guard gets an order. Strikes are planned on a one-thread pool, as in the
app, so planning shares the interpreter with the tick the way it does in the server.
Ticks run back to back in simulated time (``now_s`` advances by 1/60 s); the figure
is each tick's wall time, against the 60 Hz budget. A tick over budget is late.

``locomotion_costs``: the same world with no orders, 1 and 20 fighters only moving (guard,
turns and steps after the circling head), against issue 12's per-tick p99 targets.

``order_path``: one fighter, orders one after the other: the time from the order
call to the planning thread starting (the paper's 3 ms "order to search"), and the
planner's own search and adaptation times (the paper's 0.28 s and 40 ms hand-off).
While a plan is in flight the ticks are paced in real time (the app sleeps between
ticks), so the planning thread is not starved by a busy loop; the first order warms
the caches and is not counted.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, cast

import numpy as np

from sparring.bench import stats
from sparring.bench.live import library, planner
from sparring.server import config
from sparring.server.behaviour.fighter import State
from sparring.server.behaviour.strike import PlanRequest, StrikePlan
from sparring.server.behaviour.world import ORDERS, World
from sparring.server.input.samples import PoseSample
from sparring.server.motion import characters

RATE_HZ = 60.0
BUDGET_MS = 1e3 / RATE_HZ
LOCOMOTION_P99_TARGET_MS = {1: 1.0, 20: 5.0}  # fighters moving -> tick p99 (issue 12)
_Q = np.array([0.0, 0.0, 0.0, 1.0])


def _world(n: int, submit: Callable[[PlanRequest], Future[StrikePlan]]) -> World:
    names = sorted(characters.library())
    fighters = [{"id": i, "character": names[i % len(names)]} for i in range(n)]
    cfg = config.load(None, {"record_dir": "", "fighters": fighters}, environ={})
    return World(cfg, library(), characters.library(), submit, 0.0)


def _head(t_s: float) -> np.ndarray:
    """A user walking slowly round a 0.6 m circle, head at 1.6 m."""
    a = 0.3 * t_s
    return np.array([0.6 * np.sin(a), 1.6, 0.6 * np.cos(a) - 0.6])


def _tick_all(world: World, seconds: float, warm_s: float, order_every_s: float | None,
              pace: Callable[[], None] | None = None) -> np.ndarray:  # fmt: skip
    """Tick ``seconds`` of simulated time; wall time of the ticks after ``warm_s``
    (``order_every_s`` None: no orders)."""
    dt = 1.0 / RATE_HZ
    n_ticks = round((warm_s + seconds) * RATE_HZ)
    every = max(1, round(order_every_s * RATE_HZ)) if order_every_s else 0
    ids = list(world.fighters)
    out = []
    for k in range(n_ticks):
        t = k * dt
        world.offer_sample(PoseSample("head", t, _head(t), _Q, "osc"))
        if every and k % every == 0 and k * dt > 1.0:
            fid = ids[(k // every) % len(ids)]
            if world.fighters[fid].state == State.GUARD:
                world.order(ORDERS[(k // every) % 4], t, fid)
        t0 = time.perf_counter()
        world.tick(t)
        wall = time.perf_counter() - t0
        if t >= warm_s:
            out.append(wall)
        if pace:
            pace()
    return np.array(out)


def tick_costs(counts: Sequence[int] = (1, 3, 10, 30, 100, 300), seconds: float = 4.0,
               warm_s: float = 2.0, order_every_s: float = 0.25,
               stop_ms: float = 4 * BUDGET_MS) -> dict[str, Any]:  # fmt: skip
    """Tick wall time per fighter count (stops growing once the median passes ``stop_ms``)."""
    base = stats.baseline_s()
    rows: dict[str, Any] = {}
    with ThreadPoolExecutor(1, thread_name_prefix="plan") as pool:
        for n in counts:
            w = _world(n, lambda req: cast("Future[StrikePlan]", pool.submit(req.run, planner())))
            t = _tick_all(w, seconds, warm_s, order_every_s)
            strikes = sum(
                f.state in (State.STRIKING, State.RETRACTING) for f in w.fighters.values()
            )
            rows[str(n)] = stats.summary(t, "ms") | {
                "late_share": float(np.mean(t * 1e3 > BUDGET_MS)),
                "ratio_to_baseline": stats.ratio_to_baseline(t, base),
                "striking_at_end": int(strikes),
            }
            if float(np.median(t)) * 1e3 > stop_ms:
                break
    fit = [int(n) for n, r in rows.items() if r["p99_ms"] <= BUDGET_MS]
    return {
        "rate_hz": RATE_HZ, "budget_ms": BUDGET_MS, "counts": rows,
        "max_fighters_p99_within_budget": max(fit) if fit else 0,
        "baseline": stats.summary(base, "us"),
    }  # fmt: skip


def _no_plans(request: PlanRequest) -> Future[StrikePlan]:
    raise AssertionError(f"no strike is ordered here, yet {request.kind} was asked")


def locomotion_costs(seconds: float = 4.0, warm_s: float = 2.0) -> dict[str, Any]:
    """Ticks of fighters that only move (follow the circling head: guard, turns, steps),
    no orders and no planning beside them, against issue 12's targets (p99 per tick)."""
    base = stats.baseline_s()
    rows: dict[str, Any] = {}
    for n, target_ms in LOCOMOTION_P99_TARGET_MS.items():
        t = _tick_all(_world(n, _no_plans), seconds, warm_s, None)
        row = stats.summary(t, "ms")
        rows[str(n)] = row | {
            "target_p99_ms": target_ms,
            "meets_target": bool(row["p99_ms"] <= target_ms),
            "ratio_to_baseline": stats.ratio_to_baseline(t, base),
        }
    return {"counts": rows, "baseline": stats.summary(base, "us")}


def order_path(orders: int = 40) -> dict[str, Any]:
    """Order -> planning start, and the planner's search / adaptation times, ms."""
    base = stats.baseline_s()
    ordered: list[float] = []
    started: list[float] = []
    plans: list[StrikePlan] = []

    with ThreadPoolExecutor(1, thread_name_prefix="plan") as pool:

        def submit(request: PlanRequest) -> Future[StrikePlan]:
            def job() -> StrikePlan:
                started.append(time.perf_counter() - ordered[-1])
                plan = request.run(planner())
                assert isinstance(plan, StrikePlan)
                plans.append(plan)
                return plan

            return pool.submit(job)

        w = _world(1, submit)
        dt = 1.0 / RATE_HZ
        k = 0
        while len(plans) < orders + 1 and k < orders * 400:
            t = k * dt
            w.offer_sample(PoseSample("head", t, np.array([0.0, 1.6, 0.0]), _Q, "osc"))
            if t > 3.0 and w.fighters[0].state == State.GUARD and len(ordered) == len(plans):
                ordered.append(time.perf_counter())
                if not w.order(ORDERS[len(ordered) % 4], t).accepted:
                    ordered.pop()
            w.tick(t)
            if len(plans) < len(ordered):  # a plan in flight: tick in real time, as the app
                time.sleep(dt)
            k += 1
    started, plans = started[1:], plans[1:]  # the first order warms the caches
    out: dict[str, Any] = {"baseline": stats.summary(base, "us")}
    for key, ms in (("order_to_search", np.array(started) * 1e3),
                    ("search", np.array([p.search_ms for p in plans])),
                    ("handoff", np.array([p.adapt_ms for p in plans]))):  # fmt: skip
        out[key] = stats.summary(ms / 1e3, "ms") | {
            "ratio_to_baseline": stats.ratio_to_baseline(ms / 1e3, base)
        }
    out["samples_ms"] = {
        "order_to_search": [round(float(x) * 1e3, 4) for x in started],
        "search": [round(p.search_ms, 4) for p in plans],
        "handoff": [round(p.adapt_ms, 4) for p in plans],
    }
    return out
