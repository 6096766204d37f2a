"""`sparring bench adapt`: the adaptation's costs beside the paper's figures.

Paper (Pentium 4, 3.6 GHz): 88 us per character-frame for scaling + foot
correction (and for a constraint one limb can meet), 515 us when arm, clavicle and
abdomen are needed, 1240 us worst case (unreachable). The issue's targets: 100
characters adapted in one tick <= 5 ms in total (<= 50 us per character-frame) and
a worst-case constraint solve <= 1 ms. Every figure is a median and p99 over
repeated calls in one run, with its ratio to the same-run numpy baseline of
``sparring.bench.stats`` (these machines are shared: compare ratios across runs, not
microseconds). The naive baseline copies the actor's joint angles and root path
onto the character; its hit error (and support-foot drift) is what the
representation and the solver remove.
"""

from __future__ import annotations

import functools
import itertools
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from sparring.bench import stats
from sparring.server.adapt import body as bd
from sparring.server.adapt import decode as dc
from sparring.server.adapt import feet, pipeline, solve
from sparring.server.adapt import representation as rp
from sparring.server.library import catalog
from sparring.server.motion import characters, kinematics

PAPER_US = {"scale_feet": 88.0, "limb_only": 88.0, "three_parts": 515.0, "unreachable": 1240.0}
TARGET = {"tick_100_ms": 5.0, "per_character_frame_us": 50.0, "worst_solve_us": 1000.0}
#: Offsets from each body's own contact point for the solve cases, metres.
CASES = {
    "limb_only": (0.0, -0.05, -0.08),
    "three_parts": (0.0, 0.1, 0.12),
    "unreachable": (0.0, 0.6, 1.5),
}
CLIPS = {
    "punch-left": "punch-middle-left",
    "punch-right": "punch-middle-right",
    "kick-left": "kick-middle-left",
    "kick-right": "kick-middle-right",
}


def _clip(name: str) -> tuple[rp.Rep, np.ndarray, catalog.ClipInfo, np.ndarray]:
    info = catalog.clip_info(name)
    m = catalog.load_motion(name)
    grot, gpos = kinematics.forward(m.skeleton, m.lrot, m.lpos_m)
    planted = feet.detect(feet.toe_bases(gpos), m.frame_time_s)
    return rp.encode(gpos, grot, bd.body_of(m.skeleton)), planted, info, gpos


def _fig(
    samples_s: np.ndarray,
    base_s: np.ndarray,
    per: int = 1,
    paper: str | None = None,
    target_us: float | None = None,
) -> dict[str, Any]:
    per_s = samples_s / per
    out: dict[str, Any] = stats.summary(per_s)
    out["ratio_to_baseline"] = stats.ratio_to_baseline(per_s, base_s)
    if paper:
        out["paper_us"] = PAPER_US[paper]
        out["vs_paper"] = out["p50_us"] / PAPER_US[paper]
    if target_us is not None:
        out["target_us"] = target_us
        out["meets_target"] = bool(out["p50_us"] <= target_us)
    return out


def _scale_feet(repeat: int, base: np.ndarray, chars: list[characters.Character]) -> dict[str, Any]:
    """Decode with foot correction: one frame alone, a whole clip, 100 characters."""
    rep, planted, _, _ = _clip("punch-middle-left")
    kid = bd.body_of(characters.library()["kid"].skeleton)
    one = rep.take(slice(0, 1))
    ft1 = dc.FootTargets(np.zeros((1, 2, 3)), np.ones((1, 2)))
    t1 = stats.time_calls(lambda: dc.decode(one, kid, ft1), repeat=repeat)
    ftc = pipeline.plan_feet(rep, kid, planted)
    tc = stats.time_calls(lambda: dc.decode(rep, kid, ftc), repeat=max(repeat // 4, 10))
    n = 100
    crowd = bd.stack([chars[i % len(chars)].skeleton for i in range(n)])
    frames = rep.take(np.arange(n) % rep.shape[0])
    ftn = dc.FootTargets(np.zeros((n, 2, 3)), np.ones((n, 2)))
    tn = stats.time_calls(lambda: dc.decode(frames, crowd, ftn), repeat=max(repeat // 4, 10))
    return {
        "one_frame_alone": _fig(t1, base, paper="scale_feet"),
        "per_frame_in_clip": _fig(
            tc,
            base,
            per=rep.shape[0],
            paper="scale_feet",
            target_us=TARGET["per_character_frame_us"],
        )
        | {"frames": rep.shape[0]},
        "per_character_frame_100_characters": _fig(
            tn, base, per=n, paper="scale_feet", target_us=TARGET["per_character_frame_us"]
        ),
    }


def _round_robin(calls: list[Callable[[], object]], repeat: int) -> np.ndarray:
    """``(len(calls), repeat)`` wall times, the calls interleaved so that the load
    spikes of a shared machine hit every case alike rather than one of them."""
    for fn in calls:
        fn()
    out = np.empty((len(calls), repeat))
    for r in range(repeat):
        for i, fn in enumerate(calls):
            t0 = time.perf_counter()
            fn()
            out[i, r] = time.perf_counter() - t0
    return out


def _solve_cases(
    repeat: int, base: np.ndarray, chars: list[characters.Character]
) -> dict[str, Any]:
    """One pose, one character, each case for every order and character (timed in
    turn). Per case: p50/p99 over all of them, and the slowest (order, character)."""
    out: dict[str, Any] = {}
    for case, offset in CASES.items():
        calls: list[Callable[[], object]] = []
        names, solved = [], []
        for (order, clip), ch in itertools.product(CLIPS.items(), chars):
            rep, _, info, _ = _clip(clip)
            c = int(info.contact_frame or 0)
            body = bd.body_of(ch.skeleton)
            posed = dc.decode(rep.take(slice(c, c + 1)), body)
            goal = posed.gpos_m[0, solve.chain(order).effector] + np.asarray(offset)
            solved.append(solve.solve(posed, body, order, goal))
            calls.append(functools.partial(solve.solve, posed, body, order, goal))
            names.append(f"{order} on {ch.name}")
        t = _round_robin(calls, max(repeat // 4, 10))
        med = np.median(t, axis=1)
        worst = int(np.argmax(med))
        target = TARGET["worst_solve_us"] if case == "unreachable" else PAPER_US[case]
        out[case] = _fig(t.ravel(), base, paper=case, target_us=target) | {
            "slowest": names[worst],
            "slowest_p50_us": float(med[worst] * 1e6),
            "slowest_meets_target": bool(med[worst] * 1e6 <= target),
            "parts": sorted({int(s.parts[0]) for s in solved}),
            "reached_share": float(np.mean([bool(s.reachable[0]) for s in solved])),
            "max_residual_m": float(max(float(s.residual_m[0]) for s in solved)),
        }
    return out


def _batch(repeat: int, base: np.ndarray, chars: list[characters.Character]) -> dict[str, Any]:
    """One tick: n characters, each at its own frame, decoded with planted feet,
    solved towards a target, and turned into local rotations (what is streamed)."""
    rep, _, info, _ = _clip("punch-middle-left")
    order, c = "punch-left", int(info.contact_frame or 0)
    out: dict[str, Any] = {}
    for n in (1, 10, 100):
        body = bd.stack([chars[i % len(chars)].skeleton for i in range(n)])
        frames = rep.take(np.arange(n) % rep.shape[0])
        ft = dc.FootTargets(np.zeros((n, 2, 3)), np.ones((n, 2)))
        natural = dc.decode(rep.take(np.full(n, c)), body).gpos_m[:, solve.chain(order).effector]
        goal = natural + np.array([0.0, 0.03, 0.05])

        def tick(
            frames: rp.Rep = frames,
            body: bd.Body = body,
            ft: dc.FootTargets = ft,
            goal: np.ndarray = goal,
        ) -> None:
            s = solve.solve(dc.decode(frames, body, ft), body, order, goal)
            dc.local(s.posed, body)

        t = stats.time_calls(tick, repeat=max(repeat // 4, 10))
        fig = stats.summary(t, "ms") | {"ratio_to_baseline": stats.ratio_to_baseline(t, base)}
        per = float(np.median(t)) * 1e6 / n
        fig |= {
            "us_per_character_frame": per,
            "paper_us_per_character_frame": 88.0,
            "meets_per_frame_target": bool(per <= TARGET["per_character_frame_us"]),
        }
        if n == 100:
            fig |= {
                "target_ms": TARGET["tick_100_ms"],
                "meets_target": bool(fig["p50_ms"] <= TARGET["tick_100_ms"]),
            }
        out[str(n)] = fig
    return out


def _naive(chars: list[characters.Character]) -> dict[str, Any]:
    """Hit error at contact and support-foot drift: the actor's joint angles and root
    path copied onto each character (naive) vs this adaptation, for targets near
    each character's own reach (its adapted contact point + offsets)."""
    errs: dict[str, list[float]] = {"naive_m": [], "adapted_m": []}
    drift: dict[str, list[float]] = {"naive_m": [], "adapted_m": []}
    bodies = bd.stack([ch.skeleton for ch in chars])
    offsets = [np.array(v) for v in itertools.product((-0.05, 0.05), (-0.05, 0.05), (0.0,))]
    for order, name in CLIPS.items():
        m = catalog.load_motion(name)
        rep, planted, info, _ = _clip(name)
        contact = int(info.contact_frame or 0)
        eff = solve.chain(order).effector
        natural = dc.decode(rep.take(slice(contact, contact + 1)), bodies.per_character()).gpos_m[
            :, 0, eff
        ]
        first, last = pipeline.window(order, planted, contact)
        sup = pipeline.support_side(
            order, planted, first, last, pipeline.side_of(info.support_joint)
        )
        for i, ch in enumerate(chars):
            lpos = np.broadcast_to(ch.skeleton.offsets_m, m.lpos_m.shape).copy()
            lpos[:, 0] = m.lpos_m[:, 0]
            _, g = kinematics.forward(ch.skeleton, m.lrot, lpos)
            for off in offsets:
                target = natural[i] + off
                errs["naive_m"].append(float(np.linalg.norm(g[contact, eff] - target)))
                s = pipeline.adapt(
                    rep, planted, bd.body_of(ch.skeleton), order, target, contact, support=sup
                )
                errs["adapted_m"].append(float(s.residual_m))
            for key, gp in (("naive_m", g), ("adapted_m", s.gpos_m)):
                tb = gp[first : last + 1, bd.TOE_BASES[sup]]
                drift[key].append(float(np.max(np.linalg.norm((tb - tb[:1])[:, [0, 2]], axis=-1))))
    out: dict[str, Any] = {}
    for k in errs:
        e, d = np.array(errs[k]), np.array(drift[k])
        out[k.removesuffix("_m")] = {
            "hit_error_median_m": float(np.median(e)),
            "hit_error_max_m": float(e.max()),
            "hits_within_1cm": float(np.mean(e < 0.01)),
            "support_drift_max_m": float(d.max()),
            "cases": int(e.size),
        }
    return out


def run(repeat: int = 200) -> dict[str, Any]:
    """Every figure, measured in this run (baseline timed before and after)."""
    base0 = stats.baseline_s()
    chars = list(characters.library().values())
    scale = _scale_feet(repeat, base0, chars)
    solves = _solve_cases(repeat, base0, chars)
    batch = _batch(repeat, base0, chars)
    base = np.concatenate((base0, stats.baseline_s()))
    return {
        "machine": stats.machine(),
        "baseline": stats.summary(base)
        | {"drift": float(np.median(base[200:]) / np.median(base0))},
        "targets": TARGET | {"paper_us": PAPER_US},
        "scale_feet": scale,
        "solve": solves,
        "tick_batch": batch,
        "naive_baseline": _naive(chars),
    }


def table(r: dict[str, Any]) -> str:
    """The figures as text lines."""
    lines = [
        f"machine: {r['machine']['cpu']} ({r['machine']['cores']} cores); baseline "
        f"p50 {r['baseline']['p50_us']:.1f} us"
    ]
    for key, f in r["scale_feet"].items():
        ok = "" if "meets_target" not in f else ("  ok" if f["meets_target"] else "  MISSED")
        lines.append(
            f"scale+feet {key:38s} p50 {f['p50_us']:8.1f} us  p99 {f['p99_us']:8.1f} us"
            f"  paper {f['paper_us']:.0f} us  x{f['ratio_to_baseline']:.2f} base{ok}"
        )
    for case, f in r["solve"].items():
        ok = "  ok" if f["meets_target"] else "  MISSED"
        lines.append(
            f"solve {case:43s} p50 {f['p50_us']:8.1f} us  p99 {f['p99_us']:8.1f} us"
            f"  paper {f['paper_us']:.0f} us  target {f['target_us']:.0f} us{ok}"
            f"  (slowest {f['slowest']} {f['slowest_p50_us']:.0f} us, parts {f['parts']}, "
            f"max residual {f['max_residual_m']:.4f} m)"
        )
    for n, f in r["tick_batch"].items():
        lines.append(
            f"tick, {n:>3} characters{'':26s} p50 {f['p50_ms']:8.3f} ms  p99 "
            f"{f['p99_ms']:8.3f} ms  {f['us_per_character_frame']:.1f} us per "
            f"character-frame (paper 88, target 50)"
        )
    for k, f in r["naive_baseline"].items():
        lines.append(
            f"{k:8s} hit error median {f['hit_error_median_m']:.4f} m  max "
            f"{f['hit_error_max_m']:.4f} m  within 1 cm {f['hits_within_1cm']:.0%}  "
            f"support drift max {f['support_drift_max_m']:.4f} m"
        )
    return "\n".join(lines)
