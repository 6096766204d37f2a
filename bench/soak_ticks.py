"""The soak's view of the tick: lateness targets, garbage collections, frames skipped.

Lateness comes from the server's own deadlines (``/api/health``), collections from its
``gc`` field (``server/collector.py``: every collection timed through ``gc.callbacks``,
and counted as "in tick" when it started while a tick was being computed), taken as the
difference between the end of the idle phase and the end of the load. Frames skipped are
counted by the fast viewers themselves: each frame carries the tick's id, so a viewer that
saw ids 100..400 and received 280 frames missed 21 of 301.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from sparring.bench.soak import Load, Tally

# Issue 14's targets: p99 <= 2 ms and no tick later than 5 ms at 100 viewers; p99 <= 5 ms
# at 300 (no bound on the max there).
TARGETS_MS: dict[int, dict[str, float | None]] = {
    100: {"p99": 2.0, "max": 5.0},
    300: {"p99": 5.0, "max": None},
}


def targets(viewers: int) -> dict[str, float | None]:
    """The targets for the smallest viewer count in ``TARGETS_MS`` at or above ``viewers``."""
    for n in sorted(TARGETS_MS):
        if viewers <= n:
            return dict(TARGETS_MS[n])
    return {"p99": None, "max": None}


def lateness_checks(viewers: int, final: dict[str, Any], base: np.ndarray) -> dict[str, Any]:
    """p99 and max against the targets and, as ratios, against the same-run baseline."""
    base_ms = float(np.median(base)) * 1e3
    p99, worst = final["tick_late_p99_ms"], final["tick_late_max_ms"]
    goal = targets(viewers)
    return {
        "target_max_ms": goal["max"],
        "meets_max_target": None if goal["max"] is None else worst <= goal["max"],
        "ratio_p99_to_baseline": p99 / base_ms,
        "ratio_max_to_baseline": worst / base_ms,
    }


MACHINE_SLACK_S = 0.05  # a server tick this close to one of the probe's stalls shares its cause


def late_ticks_report(loaded: dict[str, Any], probe: dict[str, Any]) -> dict[str, Any]:
    """The server's ticks over 5 ms in the loaded window, each marked by whether the probe
    process beside it (``sparring.bench.hiccup``) stalled within ``MACHINE_SLACK_S``: both
    clocks are the machine's monotonic one, so a stall of both is the machine's, not the
    server's (another process, the hypervisor)."""
    stalls = np.array([s[0] for s in probe.get("stalls", ())])
    ticks = [
        {"t_s": t, "late_ms": late, "machine_stall": bool(stalls.size)
         and float(np.min(np.abs(stalls - t))) <= MACHINE_SLACK_S}
        for t, late in loaded.get("late_ticks", ())
    ]  # fmt: skip
    own = [x["late_ms"] for x in ticks if not x["machine_stall"]]
    return {
        "source": "GET /api/health late_ticks against the probe's stalls, same clock",
        "over_5ms": len(ticks),
        "with_a_machine_stall": len(ticks) - len(own),
        "server_own": len(own),
        "server_own_max_ms": max(own, default=None),
        "ticks": ticks,
    }


def gc_report(idle: dict[str, Any], final: dict[str, Any]) -> dict[str, Any]:
    """Collections during the load, per generation: counts by where they ran, pauses (ms)."""
    before, after = idle["gc"]["generations"], final["gc"]["generations"]
    counted = ("count", "scheduled", "in_tick", "delayed_tick", "total_ms")
    gens = [
        {**{k: a[k] - b[k] for k in counted}, "max_ms": a["window_max_ms"]}
        for b, a in zip(before, after, strict=True)
    ]
    return {
        "source": "the server's gc.callbacks timings (GET /api/health, field gc)",
        "automatic": final["gc"]["automatic"],
        "frozen_objects": final["gc"]["frozen_objects"],
        "generations": gens,
        **{k: sum(g[k] for g in gens) for k in ("count", "in_tick", "delayed_tick")},
        "max_pause_ms": max(g["max_ms"] for g in gens),
    }


def frames_report(load: Load, tally: Tally) -> dict[str, Any]:
    """Frames the fast viewers missed, from the ids of the first and last frame each saw."""
    seen = [
        (ids[1] - ids[0] + 1, n)
        for ids, n in zip(tally.frame_ids[load.slow :], tally.frames[load.slow :], strict=True)
        if ids is not None
    ]
    expected = sum(e for e, _ in seen)
    received = sum(n for _, n in seen)
    return {
        "fast_viewers_counted": len(seen),
        "frames_expected": expected,
        "frames_received": received,
        "skipped_fraction": (expected - received) / expected if expected else None,
    }


def _ms(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.2f} ms"


def table_lines(r: dict[str, Any]) -> list[str]:
    g, f, t, lt = r["gc"], r["frames"], r["tick_lateness"], r["late_ticks"]
    per_gen = ", ".join(
        f"gen{i} {x['count']} (max {x['max_ms']:.1f} ms)" for i, x in enumerate(g["generations"])
    )
    skipped = f["skipped_fraction"]
    cost, extra = t["compute_ms"], t["extra_compute_ms"]
    return [
        f"tick compute   p50 {_ms(cost['p50'])}, p99 {_ms(cost['p99'])}, max {_ms(cost['max'])}; "
        f"{t['extra_ticks']} extra ticks (plans, contacts): p50 {_ms(extra['p50'])}, "
        f"max {_ms(extra['max'])}",
        f"tick max       {t['max_ms']:.3f} ms (target {t['target_max_ms']} ms; "
        f"{_ms(t['max_ms_connecting'])} while the viewers connect, "
        f"{_ms(t['max_ms_with_the_closing'])} with their closing); ratio to "
        f"baseline p50 {t['ratio_p50_to_baseline']:.2f}, p99 {t['ratio_p99_to_baseline']:.2f}, "
        f"max {t['ratio_max_to_baseline']:.2f}",
        f"ticks > 5 ms   {lt['over_5ms']} in the loaded window, {lt['with_a_machine_stall']} "
        f"with a stall of the probe beside it, {lt['server_own']} the server's own "
        f"(max {_ms(lt['server_own_max_ms'])})",
        f"collections    {g['count']}, {g['in_tick']} inside a tick, {g['delayed_tick']} past a "
        f"deadline: {per_gen}; automatic {g['automatic']}, {g['frozen_objects']} frozen",
        f"frames skipped {'n/a' if skipped is None else f'{100 * skipped:.2f} %'} of "
        f"{f['frames_expected']} due to {f['fast_viewers_counted']} fast viewers",
    ]
