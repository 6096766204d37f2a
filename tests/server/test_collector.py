"""Garbage collection stays out of the tick: the start-up heap frozen, collections scheduled.

The mechanism, not its timing: a running server has frozen its start-up heap and turned
automatic collection off; every collection that then runs (cyclic garbage made on purpose
drives all three generations) is one the tick loop scheduled between ticks, none inside
one; stopping gives collection back.
"""

from __future__ import annotations

import gc
import itertools
import time
from typing import Any

import httpx

from sparring.bench.live import running
from sparring.server.collector import GcWatch, IdleCollector


def _cycles(n: int) -> None:
    """``n`` pairs of objects that only a collection can free."""
    for _ in range(n):
        a: list[Any] = []
        b = [a]
        a.append(b)


def _gc_health(port: int) -> dict[str, Any]:
    health = httpx.get(f"http://127.0.0.1:{port}/api/health").json()
    gc_stats: dict[str, Any] = health["gc"]
    return gc_stats


def test_a_running_server_freezes_its_heap_and_collects_only_between_ticks() -> None:
    with running(gc="idle") as live:
        assert gc.get_freeze_count() > 10_000  # the clips, characters, FastAPI's models...
        assert not gc.isenabled()
        deadline = time.monotonic() + 30
        while _gc_health(live.http_port)["generations"][2]["count"] == 0:
            assert time.monotonic() < deadline, _gc_health(live.http_port)
            _cycles(2000)
            time.sleep(0.005)
        stats = _gc_health(live.http_port)
    assert stats["automatic"] is False and stats["frozen_objects"] > 10_000
    for gen in stats["generations"]:
        assert gen["count"] > 0, stats
        assert gen["scheduled"] == gen["count"], stats
        assert gen["in_tick"] == 0, stats
    assert gc.isenabled() and gc.get_freeze_count() == 0  # stop gave it all back


def test_with_cpython_s_collector_the_watch_sees_collections_it_did_not_schedule() -> None:
    with running(gc="python") as live:
        assert gc.isenabled() and gc.get_freeze_count() == 0
        _cycles(20_000)
        stats = _gc_health(live.http_port)
    gen0 = stats["generations"][0]
    assert stats["automatic"] is True
    assert gen0["count"] > 0 and gen0["scheduled"] == 0, stats


def test_young_generations_wait_for_idle_time_unless_their_backlog_is_large() -> None:
    watch = GcWatch()
    collector = IdleCollector("idle", watch)
    collector.start()
    try:
        gc.collect()
        _cycles(gc.get_threshold()[0])  # just over one threshold of gen-0 objects
        assert collector.due(0.0) is None  # no time left: it waits
        assert collector.due(0.010) == 0
        _cycles(10 * gc.get_threshold()[0])
        assert collector.due(0.0) == 0  # ten thresholds behind: collected anyway
        watch.install()
        assert collector.collect(0.0) == 0
        assert watch.generations[0].scheduled == 1
    finally:
        watch.uninstall()
        collector.stop()
    assert gc.isenabled()


def test_the_watch_counts_a_collection_running_past_the_deadline_as_a_delayed_tick() -> None:
    ticks = itertools.count()
    watch = GcWatch(clock=lambda: float(next(ticks)))  # 0 at the start, 1 at the end
    watch.where, watch.next_deadline_s = "tick", 0.5
    watch.install()
    try:
        gc.collect(0)
    finally:
        watch.uninstall()
    g = watch.generations[0]
    assert (g.count, g.in_tick, g.delayed_tick, g.scheduled) == (1, 1, 1, 0)
    assert g.max_s == 1.0
    assert watch.snapshot(window_s=10.0)["generations"][0]["window_max_ms"] == 1000.0
