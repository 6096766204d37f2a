"""Garbage collection kept out of the tick: timed, frozen after start-up, run in idle time.

CPython's cyclic collector runs whenever enough container objects were allocated, in the
middle of whatever allocated the last one. With a hundred viewers the stream allocates a
few hundred thousand short-lived objects a second (coroutines, futures, handles, ASGI
dicts), so collections are frequent; a generation-2 one walks every tracked object (the
start-up heap: clips, characters, FastAPI's models, ~150k objects) and took 100-220 ms.

What is done about it, in ``IdleCollector``:
- The start-up heap is collected once and frozen (``gc.freeze``): it is never garbage, so
  later collections skip it.
- Automatic collection is off; the tick loop calls ``collect`` after each tick, when the
  time left before the next deadline is known, and young generations are collected there
  at CPython's own thresholds. Generation 2 (everything allocated since the freeze) runs
  only when the time left allows, or after ``FULL_EVERY_S`` whatever the time left, so
  cycles are still reclaimed under overload.

``GcWatch`` times every collection (``gc.callbacks``) and counts those that ran inside a
tick, for ``/api/health`` and ``sparring bench soak``.
"""

from __future__ import annotations

import gc
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

GENERATIONS = 3
RECENT = 4096  # collections remembered for the windowed maximum (a minute's worth, or more)
FULL_EVERY_S = 10.0  # a generation-2 collection at least this often, idle time or not
FULL_BUDGET_S = 0.004  # time left before the next deadline that generation 2 needs at least
YOUNG_BUDGET_S = 0.001  # and generations 0 and 1
FORCE_BACKLOG = 10.0  # thresholds' worth of young objects after which they are collected anyway


@dataclass
class GenerationStats:
    """Collections of one generation since the watch was installed; pauses in seconds."""

    count: int = 0
    scheduled: int = 0  # run by IdleCollector between ticks
    in_tick: int = 0  # started while a tick was being computed
    delayed_tick: int = 0  # still running at the next tick's deadline
    total_s: float = 0.0
    max_s: float = 0.0

    def add(self, pause_s: float, where: str, late: bool) -> None:
        self.count += 1
        self.scheduled += where == "scheduled"
        self.in_tick += where == "tick"
        self.delayed_tick += late
        self.total_s += pause_s
        self.max_s = max(self.max_s, pause_s)


class GcWatch:
    """Times collections through ``gc.callbacks``, and says where each one ran.

    The tick loop sets ``where`` ("tick" while computing a tick, "scheduled" around its own
    collections, "loop" otherwise) and ``next_deadline_s`` (``clock``'s time of the next
    tick), so a collection still running at a deadline is counted as having delayed a tick.
    """

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self.clock = clock
        self.generations = [GenerationStats() for _ in range(GENERATIONS)]
        self.recent: deque[tuple[float, int, float]] = deque(maxlen=RECENT)  # end, gen, pause
        self.where = "loop"
        self.next_deadline_s = float("inf")
        self.frozen_objects = 0  # counting them walks the frozen heap (0.4 ms): kept at freeze
        self._start: tuple[float, str] | None = None

    def install(self) -> None:
        if self._callback not in gc.callbacks:
            gc.callbacks.append(self._callback)

    def uninstall(self) -> None:
        if self._callback in gc.callbacks:
            gc.callbacks.remove(self._callback)

    def _callback(self, phase: str, info: dict[str, Any]) -> None:
        if phase == "start":
            self._start = (self.clock(), self.where)
        elif self._start is not None:
            (start_s, where), end_s = self._start, self.clock()
            gen = info["generation"]
            late = start_s < self.next_deadline_s < end_s
            self.generations[gen].add(end_s - start_s, where, late)
            self.recent.append((end_s, gen, end_s - start_s))
            self._start = None

    def snapshot(self, window_s: float) -> dict[str, Any]:
        """Per generation: counts, total and max pause (ms), and the max over ``window_s``."""
        since = self.clock() - window_s
        return {
            "frozen_objects": self.frozen_objects,
            "automatic": gc.isenabled(),
            "generations": [self._generation(i, since) for i in range(GENERATIONS)],
        }

    def _generation(self, gen: int, since_s: float) -> dict[str, Any]:
        g = self.generations[gen]
        window = [p for end, k, p in self.recent if k == gen and end >= since_s]
        return {
            "count": g.count,
            "scheduled": g.scheduled,
            "in_tick": g.in_tick,
            "delayed_tick": g.delayed_tick,
            "total_ms": g.total_s * 1e3,
            "max_ms": g.max_s * 1e3,
            "window_max_ms": max(window, default=0.0) * 1e3,
        }


class IdleCollector:
    """Collections on the tick loop's terms: ``start`` once serving, ``collect`` after each tick.

    Modes: "python" leaves CPython alone; "freeze" freezes the start-up heap only; "idle" also
    turns automatic collection off, and ``collect(time_left_s)`` runs at most one collection
    per tick: the oldest generation whose count is over CPython's own threshold (so young
    generations are collected about as often as CPython would), if the time left before the
    next deadline allows it. Generation 2 needs twice its last pause (and ``FULL_BUDGET_S``)
    unless the last one is ``FULL_EVERY_S`` old; young ones ``YOUNG_BUDGET_S`` unless their
    backlog reaches ``FORCE_BACKLOG`` thresholds: under overload, memory still comes back.
    """

    def __init__(self, mode: str, watch: GcWatch) -> None:
        self.mode = mode
        self.watch = watch
        self._thresholds = gc.get_threshold()
        self._last_full_s = watch.clock()
        self._full_pause_s = 0.0
        self.managing = False

    def start(self) -> None:
        """Collect and freeze what start-up built; in "idle" mode, take over collection."""
        if self.mode == "python":
            return
        gc.collect()
        gc.freeze()
        self.watch.frozen_objects = gc.get_freeze_count()
        if self.mode == "idle":
            gc.disable()
            self.managing = True
        self._last_full_s = self.watch.clock()

    def stop(self) -> None:
        """Give collection back to CPython, and the frozen heap back to it."""
        if self.managing:
            gc.enable()
            self.managing = False
        if self.mode != "python":
            gc.unfreeze()
            self.watch.frozen_objects = 0

    def due(self, time_left_s: float) -> int | None:
        """The generation to collect now, or None."""
        counts = gc.get_count()
        if counts[2] >= self._thresholds[2]:
            overdue = self.watch.clock() - self._last_full_s >= FULL_EVERY_S
            if overdue or time_left_s >= max(FULL_BUDGET_S, 2.0 * self._full_pause_s):
                return 2
        for gen in (1, 0):
            backlog = counts[gen] / self._thresholds[gen]
            if backlog >= 1.0 and (time_left_s >= YOUNG_BUDGET_S or backlog >= FORCE_BACKLOG):
                return gen
        return None

    def collect(self, time_left_s: float) -> int | None:
        """Run the collection that is due, if any; returns its generation."""
        gen = self.due(time_left_s) if self.managing else None
        if gen is None:
            return None
        self.watch.where = "scheduled"
        t0 = self.watch.clock()
        try:
            gc.collect(gen)
        finally:
            self.watch.where = "loop"
        if gen == 2:
            self._last_full_s = self.watch.clock()
            self._full_pause_s = self._last_full_s - t0
        return gen
