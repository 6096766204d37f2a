"""Accuracy over a grid of targets: every character, every order, three pipelines.

The grid (``Grid``) spans target heights 0.9 m to 2.0 m, horizontal distances across
the striking band the fighter keeps (``locomotion.BAND_H`` times the character's
height) and azimuths either side of straight ahead, in the root frame of a fighter
standing in guard at the origin facing +Z (``sparring strike``'s set-up).

Each target goes through three pipelines:

- ``adapted``: the whole offline pipeline (``query.search`` with eq. 1, then
  ``offline.run``: representation, feet, constraint solve, blending);
- ``no_eq1``: the same with the search told the character is the actor's size, so
  the target is not scaled by eq. 1 (only the clip choice differs: when the search
  makes the same choice, the adapted row is reused, as ``offline.run`` is
  deterministic);
- ``naive``: the clip the eq.-1 search chose, its joint angles and root path copied
  onto the character (no representation, no constraint solving); its error is the
  strike point's closest approach to the target over the strike (not only at the
  annotated contact), a lower bound of its miss.

Figures per target: strike-point error at contact (forward kinematics of the motion
produced, not the solver's own residual), support-foot drift (largest horizontal
slide of the support foot's ball over the strike), mean jerk of all joints against
the source clip's (the actor, same frames), the chosen clip's miss before solving
(``_scaled_miss``: scaled by the representation, no feet, no solver; what the solver
makes up) and whether the target lies within the
limb's own length (shoulder or hip in guard to the strike point, ``REACH_SHARE``): an
envelope independent of the solver, so "reachable targets hit" is not circular.
"""

from __future__ import annotations

import itertools
import multiprocessing
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sparring.server.adapt import body as bd
from sparring.server.adapt import decode as dc
from sparring.server.adapt import offline
from sparring.server.adapt import representation as rp
from sparring.server.behaviour import locomotion
from sparring.server.library import catalog
from sparring.server.motion import characters, humanoid, kinematics, quat
from sparring.server.search import commands as search_commands
from sparring.server.search import query
from sparring.server.search.clips import ORDERS
from sparring.server.search.database import Database

F64 = NDArray[np.float64]
VARIANTS = ("adapted", "no_eq1", "naive")
HIT_M = 0.01
REACH_SHARE = 1.0  # the stretched limb from where it is in guard, without the trunk
FIELDS = ("error_m", "drift_m", "jerk", "jerk_source", "d_c_m", "raw_miss_m", "differs")


@dataclass(frozen=True)
class Grid:
    heights_m: tuple[float, ...] = tuple(np.round(np.linspace(0.9, 2.0, 6), 3))
    band_share: tuple[float, ...] = tuple(np.round(np.linspace(*locomotion.BAND_H, 5), 3))
    angles_deg: tuple[float, ...] = (-30.0, -15.0, 0.0, 15.0, 30.0)

    def targets(self, height_m: float) -> F64:
        """``(H, D, A, 3)`` targets for a character ``height_m`` tall (root frame, metres)."""
        h = np.array(self.heights_m)[:, None, None]
        d = (np.array(self.band_share) * height_m)[None, :, None]
        a = np.deg2rad(np.array(self.angles_deg))[None, None, :]
        x, z = d * np.sin(a), d * np.cos(a)
        return np.stack(np.broadcast_arrays(x, h, z), axis=-1)


_CACHE: dict[str, Any] = {}


def _db() -> Database:
    if "db" not in _CACHE:
        _CACHE["db"] = search_commands.open_database(None)
    db = _CACHE["db"]
    assert isinstance(db, Database)
    return db


def _clip(name: str) -> offline.Clip:
    key = f"clip:{name}"
    if key not in _CACHE:
        _CACHE[key] = offline.load_clip(name, None)
    c = _CACHE[key]
    assert isinstance(c, offline.Clip)
    return c


def _motion(name: str) -> Any:
    key = f"motion:{name}"
    if key not in _CACHE:
        _CACHE[key] = catalog.load_motion(name)
    return _CACHE[key]


def _same_choice(a: query.SearchResult, b: query.SearchResult) -> bool:
    """Same clip, start and alignment: ``offline.run`` would give the same motion."""
    return (a.clip, a.start_frame, a.align_yaw_rad, a.align_translation_m) == (
        b.clip, b.start_frame, b.align_yaw_rad, b.align_translation_m)  # fmt: skip


def _mean_jerk(gpos_m: F64, dt_s: float) -> float:
    """Mean norm of the third derivative of every joint position, m/s^3."""
    if gpos_m.shape[0] < 4:
        return float("nan")
    return float(np.linalg.norm(np.diff(gpos_m, 3, axis=0), axis=-1).mean() / dt_s**3)


def _drift(gpos_m: F64, support: int) -> float:
    toe = gpos_m[:, bd.TOE_BASES[support]]
    return float(np.linalg.norm((toe - toe[:1])[:, [0, 2]], axis=-1).max())


def _limb_reach(ch: characters.Character, order: str) -> tuple[F64, float]:
    """The limb root in guard (root frame) and the limb's stretched length, metres."""
    key = ("arm_" if order.startswith("punch") else "leg_") + order.split("-")[1]
    names = humanoid.LIMBS[key]
    skel = ch.skeleton
    lrot, root, _ = offline.guard_on(ch, 1)
    lpos = skel.offsets_m.copy()
    lpos[0] = root[0]
    _, g = kinematics.forward(skel, lrot[0], lpos)
    ix = [skel.index(n) for n in names]
    length = sum(float(np.linalg.norm(g[b] - g[a])) for a, b in itertools.pairwise(ix))
    return g[ix[0]], length


def strike(ch: characters.Character, order: str, target: F64, res: query.SearchResult | None = None
           ) -> tuple[offline.Result, query.SearchResult]:  # fmt: skip
    """``sparring strike``'s pipeline: search (unless given), align, ``offline.run``."""
    if res is None:
        posture = search_commands.pose_posture(ch, offline.GUARD)
        res = query.search(_db(), order, target, posture, ch.height_m)
    clip = _clip(res.clip).moved(res.align_yaw_rad, np.asarray(res.align_translation_m))
    return offline.run(clip, res.start_frame, res.contact_frame, order, target, ch), res


def _pipeline(ch: characters.Character, order: str, target: F64, res: query.SearchResult
              ) -> tuple[dict[str, float], int]:  # fmt: skip
    src = _clip(res.clip)
    out, _ = strike(ch, order, target, res)
    m = out.motion
    _, g = kinematics.forward(m.skeleton, m.lrot, m.lpos_m)
    eff = m.skeleton.index(ch.strike_joint(order))
    dt = src.frame_time_s
    row = {
        "error_m": float(np.linalg.norm(g[out.contact_frame, eff] - target)),
        "drift_m": _drift(out.strike.gpos_m, out.support),
        "jerk": _mean_jerk(out.strike.gpos_m, dt),
        "jerk_source": _mean_jerk(src.gpos_m[out.start_frame :], dt),
        "d_c_m": res.d_c,
    }
    return row, out.support


def _scaled_miss(ch: characters.Character, order: str, target: F64, res: query.SearchResult
                 ) -> float:  # fmt: skip
    """The chosen clip scaled onto the character by the representation (eq. 7, no foot
    planting, no constraint solving): its strike point's closest approach to the target."""
    clip = _clip(res.clip).moved(res.align_yaw_rad, np.asarray(res.align_translation_m))
    rep = rp.encode(clip.gpos_m[res.start_frame :], clip.grot[res.start_frame :], clip.body)
    g = dc.decode(rep, bd.body_of(ch.skeleton)).gpos_m
    eff = ch.skeleton.index(ch.strike_joint(order))
    return float(np.linalg.norm(g[:, eff] - target, axis=-1).min())


def _naive(ch: characters.Character, order: str, target: F64, res: query.SearchResult,
           support: int) -> dict[str, float]:  # fmt: skip
    """The chosen clip's joint angles and root path on the character, aligned as searched."""
    m = _motion(res.clip)
    lpos = np.broadcast_to(ch.skeleton.offsets_m, m.lpos_m.shape).copy()
    lpos[:, 0] = m.lpos_m[:, 0]
    _, g = kinematics.forward(ch.skeleton, m.lrot, lpos)
    q = quat.yaw_rotation(np.float64(res.align_yaw_rad))
    g = quat.apply(q, g) + np.asarray(res.align_translation_m) * np.array([1.0, 0.0, 1.0])
    eff = ch.skeleton.index(ch.strike_joint(order))
    strike = g[res.start_frame :]
    src = _clip(res.clip).gpos_m[res.start_frame :]
    return {
        # closest approach from the start frame on, not only at the annotated contact:
        # the benefit of the doubt (a naive player would at least time the hit right)
        "error_m": float(np.linalg.norm(strike[:, eff] - target, axis=-1).min()),
        "drift_m": _drift(strike, support),
        "jerk": _mean_jerk(strike, m.frame_time_s),
        "jerk_source": _mean_jerk(src, m.frame_time_s),
        "d_c_m": res.d_c,
    }


def evaluate(name: str, order: str, grid: Grid) -> dict[str, Any]:
    """Every variant over the grid for one character and order (runs in a worker)."""
    ch = characters.library()[name]
    posture = search_commands.pose_posture(ch, offline.GUARD)
    targets = grid.targets(ch.height_m)
    shape = targets.shape[:-1]
    out = {v: {f: np.full(shape, np.nan) for f in FIELDS} for v in VARIANTS}
    clips: dict[str, list[str]] = {"adapted": [], "no_eq1": []}
    limb_root, length = _limb_reach(ch, order)
    reach = np.linalg.norm(targets - limb_root, axis=-1) <= REACH_SHARE * length
    for idx in np.ndindex(*shape):
        t = targets[idx]
        res = query.search(_db(), order, t, posture, ch.height_m)
        res1 = query.search(_db(), order, t, posture, _db().actor_height_m)
        row, support = _pipeline(ch, order, t, res)
        naive = _naive(ch, order, t, res, support)
        base = {"raw_miss_m": _scaled_miss(ch, order, t, res), "differs": 0.0}
        rows = {"adapted": row | base, "naive": naive | base}
        # deterministic: the same choice gives the same motion, only d_c differs
        if _same_choice(res, res1):
            rows["no_eq1"] = rows["adapted"] | {"d_c_m": res1.d_c}
        else:
            row1, _ = _pipeline(ch, order, t, res1)
            miss = _scaled_miss(ch, order, t, res1)
            rows["no_eq1"] = row1 | {"raw_miss_m": miss, "differs": 1.0}
        clips["adapted"].append(res.clip)
        clips["no_eq1"].append(res1.clip)
        for v, r in rows.items():
            for f in FIELDS:
                out[v][f][idx] = r[f]
    return {
        "character": name, "order": order, "height_m": ch.height_m,
        "limb_length_m": length, "reach": reach.tolist(),
        "targets_m": np.round(targets, 4).tolist(), "clips": clips,
        "variants": {v: {f: np.round(a, 5).tolist() for f, a in d.items()}
                     for v, d in out.items()},
    }  # fmt: skip


def _job(args: tuple[str, str, Grid]) -> dict[str, Any]:
    return evaluate(*args)


def summarise(cells: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Pooled figures per variant. ``raw_miss``: the chosen clip scaled onto the
    character, before foot planting and solving (``_scaled_miss``; the naive row shows
    the eq.-1 choice's); ``choice_differs``: share of
    targets where the search without eq. 1 picked another clip, start or alignment."""
    out: dict[str, Any] = {}
    reach = np.concatenate([np.ravel(c["reach"]) for c in cells]).astype(bool)
    for v in VARIANTS:

        def pool(f: str, v: str = v) -> F64:
            return np.concatenate([np.ravel(c["variants"][v][f]) for c in cells])

        err, drift, jerk, src = pool("error_m"), pool("drift_m"), pool("jerk"), pool("jerk_source")
        out[v] = {
            "targets": int(err.size), "reachable_targets": int(reach.sum()),
            "error_p50_m": float(np.median(err)), "error_p99_m": float(np.percentile(err, 99)),
            "hit_within_1cm_all": float(np.mean(err < HIT_M)),
            "hit_within_1cm_reachable": float(np.mean(err[reach] < HIT_M)) if reach.any()
            else float("nan"),
            "drift_p50_m": float(np.median(drift)), "drift_p99_m": float(np.percentile(drift, 99)),
            "drift_max_m": float(drift.max()),
            "jerk_mean": float(np.nanmean(jerk)), "jerk_source_mean": float(np.nanmean(src)),
            "jerk_ratio_p50": float(np.nanmedian(jerk / src)),
            "raw_miss_p50_m": float(np.median(pool("raw_miss_m"))),
            "choice_differs": float(np.mean(pool("differs"))),
        }  # fmt: skip
    return out


def run(grid: Grid = Grid(), names: Sequence[str] | None = None,
        orders: Sequence[str] = ORDERS, workers: int = 2) -> dict[str, Any]:  # fmt: skip
    """The whole grid for every character and order, ``workers`` processes (not timed)."""
    names = list(names or characters.library())
    jobs = [(n, o, grid) for n in names for o in orders]
    if workers > 1:
        # spawn, not fork: the parent has BLAS and planner threads a fork can deadlock on
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            cells = list(pool.map(_job, jobs))
    else:
        cells = [_job(j) for j in jobs]
    return {
        "grid": {"heights_m": list(grid.heights_m), "band_share": list(grid.band_share),
                 "angles_deg": list(grid.angles_deg), "reach_share": REACH_SHARE,
                 "hit_m": HIT_M},
        "cells": cells, "summary": summarise(cells),
    }  # fmt: skip
