"""`sparring bench adapt`: the adaptation's costs beside the paper's figures.

Paper (Pentium 4, 3.6 GHz): 88 us for scaling + foot correction (and for a
constraint one limb can meet), 515 us when arm, clavicle and abdomen are needed,
1240 us worst case (unreachable). Every figure here is a median and p99 over
repeated calls in one run, with its ratio to the same-run numpy baseline of
``bench.stats``; the naive baseline copies the actor's joint angles onto the
character and shows the hit error the representation removes.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bench import stats
from server.adapt import body as bd
from server.adapt import decode as dc
from server.adapt import feet, pipeline, solve
from server.adapt import representation as rp
from server.library import catalog
from server.motion import characters, kinematics

PAPER_US = {"scale_feet": 88.0, "limb_only": 88.0, "three_parts": 515.0, "unreachable": 1240.0}


def _clip(name: str) -> tuple[rp.Rep, np.ndarray, catalog.ClipInfo, np.ndarray]:
    info = catalog.clip_info(name)
    m = catalog.load_motion(name)
    grot, gpos = kinematics.forward(m.skeleton, m.lrot, m.lpos_m)
    planted = feet.detect(feet.toe_bases(gpos), m.frame_time_s)
    return rp.encode(gpos, grot, bd.body_of(m.skeleton)), planted, info, gpos


def _fig(samples: np.ndarray, base: np.ndarray, per: int = 1, paper: str | None = None
         ) -> dict[str, Any]:
    out: dict[str, Any] = stats.summary(samples / per)
    out["ratio_to_baseline"] = stats.ratio_to_baseline(samples / per, base)
    if paper:
        out["paper_us"] = PAPER_US[paper]
    return out


def _solve_cases(rep: rp.Rep, info: catalog.ClipInfo, body: bd.Body, repeat: int,
                 base: np.ndarray) -> dict[str, Any]:
    order = f"{info.type}-{info.side}"
    c = info.contact_frame or 0
    one = rep.take(slice(c, c + 1))
    posed = dc.decode(one, body)
    eff = posed.gpos_m[0, solve.chain(order).effector]
    cases = {"limb_only": [0.0, -0.05, -0.08], "three_parts": [0.0, 0.1, 0.12],
             "unreachable": [0.0, 0.6, 1.5]}
    out: dict[str, Any] = {}
    for name, d in cases.items():
        s = solve.solve(posed, body, order, eff + d)
        goal = eff + np.asarray(d)

        def call(goal: np.ndarray = goal) -> None:
            solve.solve(posed, body, order, goal)

        t = stats.time_calls(call, repeat=repeat)
        out[name] = _fig(t, base, paper=name) | {"parts": int(s.parts[0]),
                                                  "residual_m": float(s.residual_m[0])}
    return out


def _batch(rep: rp.Rep, info: catalog.ClipInfo, chars: list[characters.Character],
           repeat: int, base: np.ndarray) -> dict[str, Any]:
    order, c = f"{info.type}-{info.side}", info.contact_frame or 0
    out: dict[str, Any] = {}
    for n in (1, 10, 100):
        body = bd.stack([chars[i % len(chars)].skeleton for i in range(n)])
        frames = rep.take(np.arange(n) % rep.shape[0])  # each character at its own frame
        ft = dc.FootTargets(np.zeros((n, 2, 3)), np.zeros((n, 2)))
        target = dc.decode(rep.take(np.full(n, c)), body).gpos_m[:, solve.chain(order).effector]

        def tick(frames: rp.Rep = frames, body: bd.Body = body, ft: dc.FootTargets = ft,
                 target: np.ndarray = target) -> None:
            goal = target + np.array([0.0, 0.03, 0.05])
            solve.solve(dc.decode(frames, body, ft), body, order, goal)

        t = stats.time_calls(tick, repeat=max(repeat // 4, 10))
        out[str(n)] = stats.summary(t, "ms") | {"us_per_character": float(np.median(t)) * 1e6 / n}
    return out


def _naive(chars: list[characters.Character]) -> dict[str, Any]:
    """Hit error at contact: angles copied vs this adaptation, target = the actor's hit."""
    errs: dict[str, list[float]] = {"naive_m": [], "adapted_m": []}
    for info in catalog.load_catalog():
        if info.contact_frame is None or info.type not in ("kick", "punch"):
            continue
        m = catalog.load_motion(info.name)
        rep, planted, _, gpos = _clip(info.name)
        j = m.skeleton.index(str(info.strike_joint))
        target = gpos[info.contact_frame, j]
        for ch in chars:
            lpos = np.broadcast_to(ch.skeleton.offsets_m, m.lpos_m.shape).copy()
            lpos[:, 0] = m.lpos_m[:, 0]
            _, g = kinematics.forward(ch.skeleton, m.lrot[info.contact_frame],
                                      lpos[info.contact_frame])
            errs["naive_m"].append(float(np.linalg.norm(g[j] - target)))
            s = pipeline.adapt(rep, planted, bd.body_of(ch.skeleton),
                               f"{info.type}-{info.side}", target, info.contact_frame)
            errs["adapted_m"].append(float(s.residual_m))
    return {k: {"median_m": float(np.median(v)), "max_m": float(np.max(v))}
            for k, v in errs.items()}


def run(repeat: int = 200) -> dict[str, Any]:
    """Every figure, measured in this run."""
    base = stats.baseline_s()
    chars = list(characters.library().values())
    rep, planted, info, _ = _clip("punch-middle-left")
    kid = bd.body_of(characters.library()["kid"].skeleton)
    one = rep.take(slice(0, 1))
    ft1 = dc.FootTargets(np.zeros((1, 2, 3)), np.ones((1, 2)))
    t1 = stats.time_calls(lambda: dc.decode(one, kid, ft1), repeat=repeat)
    ftc = pipeline.plan_feet(rep, kid, planted)
    tc = stats.time_calls(lambda: dc.decode(rep, kid, ftc), repeat=max(repeat // 4, 10))
    kick_rep, _, kick_info, _ = _clip("kick-middle-right")
    return {
        "machine": stats.machine(),
        "baseline": stats.summary(base),
        "scale_feet_one_frame": _fig(t1, base, paper="scale_feet"),
        "scale_feet_per_frame_in_clip": _fig(tc, base, per=rep.shape[0], paper="scale_feet"),
        "solve_punch": _solve_cases(rep, info, kid, repeat, base),
        "solve_kick": _solve_cases(kick_rep, kick_info, kid, repeat, base),
        "tick_batch": _batch(rep, info, chars, repeat, base),
        "hit_error": _naive(chars),
    }


def table(r: dict[str, Any]) -> str:
    """The figures as text lines."""
    lines = [f"machine: {r['machine']['cpu']} ({r['machine']['cores']} cores)"]
    for key in ("scale_feet_one_frame", "scale_feet_per_frame_in_clip"):
        f = r[key]
        lines.append(f"{key:32s} p50 {f['p50_us']:8.1f} us  p99 {f['p99_us']:8.1f} us  "
                     f"paper {f['paper_us']:.0f} us")
    for kind in ("solve_punch", "solve_kick"):
        for case, f in r[kind].items():
            lines.append(f"{kind + ' ' + case:32s} p50 {f['p50_us']:8.1f} us  p99 "
                         f"{f['p99_us']:8.1f} us  paper {f['paper_us']:.0f} us  parts "
                         f"{f['parts']}  residual {f['residual_m']:.4f} m")
    for n, f in r["tick_batch"].items():
        lines.append(f"tick, {n:>3} characters             p50 {f['p50_ms']:8.3f} ms  "
                     f"({f['us_per_character']:.1f} us per character-frame)")
    for k, f in r["hit_error"].items():
        lines.append(f"hit error {k:22s} median {f['median_m']:.4f} m  max {f['max_m']:.4f} m")
    return "\n".join(lines)
