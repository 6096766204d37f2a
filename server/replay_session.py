"""``sparring replay-session LOG``: re-run a recorded session and check its strikes.

A fresh world gets the logged inputs (head samples, markers, orders, character
changes) at their logged server times and ticks at the logged tick times. Strike
planning runs synchronously here, and strikes (and mid-strike re-adaptations) start
only at the ticks where the live run started them, so thread timing cannot make the
replay differ. The strikes that come out (clip, order, contact error) are compared
with the logged ones.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sparring.server import config, record
from sparring.server.behaviour.clips import ClipLibrary
from sparring.server.behaviour.planning import run_now
from sparring.server.behaviour.strike import Planner
from sparring.server.behaviour.world import World
from sparring.server.input.samples import MarkersSample, PoseSample
from sparring.server.motion.characters import Character

TOLERANCE_M = 1e-6


@dataclass
class Strike:
    order: str | None
    clip: str | None
    error_m: float | None
    t_s: float


@dataclass
class Outcome:
    logged: list[Strike] = field(default_factory=list)
    replayed: list[Strike] = field(default_factory=list)

    @property
    def same(self) -> bool:
        if len(self.logged) != len(self.replayed):
            return False
        return all(
            a.order == b.order and a.clip == b.clip and _close(a.error_m, b.error_m)
            for a, b in zip(self.logged, self.replayed, strict=True)
        )

    def to_dict(self) -> dict[str, Any]:
        def rows(strikes: list[Strike]) -> list[dict[str, Any]]:
            return [s.__dict__ for s in strikes]

        return {"same": self.same, "logged": rows(self.logged), "replayed": rows(self.replayed)}


def _close(a: float | None, b: float | None) -> bool:
    return (a is None and b is None) or (
        a is not None and b is not None and abs(a - b) <= TOLERANCE_M
    )


def _gate(records: list[dict[str, Any]]) -> Callable[[str, int, float], bool]:
    starts = {
        (r["kind"], r["fighter"], r["t"])
        for r in records
        if r["k"] == "event" and r["kind"] in ("strike_started", "strike_readapted")
    }
    return lambda kind, fid, now: (kind, fid, now) in starts


OnTick = Callable[[World, float, int], None]


def _feed(world: World, rec: dict[str, Any], out: Outcome, on_tick: OnTick | None) -> None:
    k, t = rec["k"], rec["t"]
    if k == "head":
        world.offer_sample(
            PoseSample(
                rec["body"], t, np.array(rec["pos"]), np.array(rec["quat"]), rec["src"], rec["tt"]
            )
        )
    elif k == "markers":
        world.offer_markers(
            MarkersSample(
                t,
                np.array(rec["pos"]).reshape(-1, 3),
                np.array(rec["ids"]),
                np.array(rec["q"]),
                rec["src"],
                rec["tt"],
            )
        )
    elif k == "order":
        world.order(rec["value"], t, rec["fighter"])
    elif k == "character":
        world.set_character(rec["value"], t, rec["fighter"])
    elif k == "autonomy":
        world.set_autonomous(rec["value"] == "on", t)
    elif k == "tick":
        ticked = world.tick(t)
        if on_tick is not None:
            on_tick(world, t, ticked.frame.frame_id)
        for e in ticked.events:
            if e.kind == "contact":
                out.replayed.append(Strike(e.order, e.extra.get("clip"), e.error_m, e.t_s))
    elif k == "event" and rec["kind"] == "contact":
        out.logged.append(Strike(rec["order"], rec["extra"].get("clip"), rec["error_m"], t))


def replay(
    path: str | Path,
    library: ClipLibrary,
    characters: dict[str, Character],
    planner: Planner,
    on_tick: OnTick | None = None,
) -> Outcome:
    """Re-run the session in ``path``; the strikes logged and the strikes recomputed.
    ``on_tick(world, now_s, frame_id)`` after every tick (e.g. ``export.Recorder.add``)."""
    records = list(record.read(path))
    if not records:
        raise record.ParseError(f"{path}: empty log")
    cfg = config.load(None, {**records[0]["config"], "record_dir": None}, environ={})
    world = World(cfg, library, characters, functools.partial(run_now, planner), 0.0)
    world.gate = _gate(records)
    out = Outcome()
    for rec in records[1:]:
        _feed(world, rec, out, on_tick)
    return out
