"""REPORT.md from the raw JSON of one ``sparring bench all`` run: every number is read
from those files here, none is typed in (the paper's figures come from the benchmark
modules' own ``PAPER_*`` constants, recorded in their JSON)."""

from __future__ import annotations

from typing import Any

from sparring.bench.plots import VARIANT_LABELS

R = dict[str, Any]
VARIANTS_NOTE = (
    "Naive retarget: the clip the eq.-1 search chose, its joint angles and root path copied "
    "onto the character, aligned as the search says; no morphology-independent "
    "representation, no foot planting, no constraint solving; its error is the strike point's "
    "closest approach over the strike (kinder than at the annotated contact). Search without "
    "eq. 1: the target is not brought to the actor's size (`query.search` given the actor's "
    'height), the rest of the pipeline unchanged. "Chosen clip\'s miss before solving": the '
    "chosen clip scaled onto the character by the morphology-independent representation, no "
    "foot planting, no constraint solving, closest approach to the target: what the solver "
    "makes up (the naive row repeats the eq.-1 choice's).\n"
)
PAPER = {"order_to_search": "3 ms", "search": "0.28 s", "handoff": "40 ms",
         "scale": "88 us", "three": "515 us", "worst": "1240 us", "rate": "25-30 Hz"}  # fmt: skip


def _n(x: Any, unit: str = "", digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and x != x):
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return f"{x}{unit}"
    return f"{x:.{digits}g}{unit}"


def _mm(x: float) -> str:
    return f"{x * 1e3:.2f} mm"


def _pc(x: float | None) -> str:
    return "-" if x is None or x != x else f"{100 * x:.1f} %"


def _table(head: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def _ratio(p50: float, base: R, unit: str) -> str:
    """Median over the same-run baseline's median (both in the same unit)."""
    b = base.get(f"p50_{unit}")
    return _n(p50 / b) if b else "-"


def _row(what: str, paper: str, f: R, unit: str, base: R, source: str) -> list[str]:
    p50, p99 = f.get(f"p50_{unit}"), f.get(f"p99_{unit}")
    ratio = f.get("ratio_to_baseline")
    ratio_s = _n(ratio) if ratio is not None else (_ratio(p50, base, unit) if p50 else "-")
    return [what, paper, _n(p50, f" {unit}"), _n(p99, f" {unit}"), _n(f.get("runs")), ratio_s,
            source]  # fmt: skip


def _rate_row(lat: R, sl: R) -> list[str]:
    """The paper's 25-30 Hz: our tick rate, frames a viewer receives, tick lateness."""
    tick = lat.get("tick_lateness", {})
    rows = sl["clients"]
    n = "10" if "10" in rows else next(iter(rows))
    rate = rows[n].get("frame_rate_hz")
    return [
        "animation rate", PAPER["rate"],
        f"{_n(lat.get('rate_hz'))} Hz tick; {_n(rate)} Hz at a viewer ({n} connected)",
        f"tick lateness p50 {_n(tick.get('p50_ms'))} ms, p99 {_n(tick.get('p99_ms'))} ms",
        _n(tick.get("runs")), "-",
        "`sparring.bench.serverlat` frame intervals; `sparring bench latency` tick deadlines",
    ]  # fmt: skip


def paper_table(r: dict[str, R]) -> str:
    s, a, op, lat = r["search"], r["adapt"], r["order_path"], r["latency"]
    one = next(iter(s["sizes"].values()))
    sf, sv = a["scale_feet"], a["solve"]
    rows = [
        _row("order -> search starts", PAPER["order_to_search"], op["order_to_search"], "ms",
             op["baseline"], "`fighters.order_path`: World.order -> planning thread starts"),
        _row("search, built-in library (16 strikes)", PAPER["search"], one["clustered"], "ms",
             s["baseline"], "`sparring bench search`, 1x, clustered"),
        _row("search inside the planner", PAPER["search"], op["search"], "ms", op["baseline"],
             "`Planner.plan` search_ms, one fighter, orders in turn"),
        _row("motion hand-off (load, convert, adapt)", PAPER["handoff"], op["handoff"], "ms",
             op["baseline"], "`Planner.plan` adapt_ms (in memory: no BVH on disk)"),
        _row("scaling + feet, per character-frame", PAPER["scale"], sf["per_frame_in_clip"], "us",
             a["baseline"], "`sparring bench adapt`, whole clip / frames"),
        _row("scaling + feet, 100 characters batched", PAPER["scale"],
             sf["per_character_frame_100_characters"], "us", a["baseline"],
             "`sparring bench adapt`, per character-frame"),
        _row("constraint, one limb", PAPER["scale"], sv["limb_only"], "us", a["baseline"],
             "`sparring bench adapt`, slowest (order, character)"),
        _row("constraint, 3 body parts", PAPER["three"], sv["three_parts"], "us", a["baseline"],
             "`sparring bench adapt`, slowest (order, character)"),
        _row("constraint, worst case (unreachable)", PAPER["worst"], sv["unreachable"], "us",
             a["baseline"], "`sparring bench adapt`, slowest (order, character)"),
        _rate_row(lat, r["serverlat"]),
        _row("order -> strike on screen (whole path)", "about 323 ms (3 + 280 + 40)",
             lat.get("order_to_strike", {}), "ms", lat["baseline"],
             "`sparring bench latency`: POST -> first striking frame"),
    ]  # fmt: skip
    head = ["figure", "paper (Pentium 4 3.6 GHz)", "ours p50", "ours p99", "runs",
            "ratio to baseline", "how measured"]  # fmt: skip
    return _table(head, rows)


def machine(meta: R) -> str:
    m = meta["machine"]
    dirty = meta["modified_files"]
    tree = f"{len(dirty)} tracked files modified in the tree ({', '.join(dirty)})" if dirty \
        else "clean tree"  # fmt: skip
    return (
        f"- machine: {m['cpu']}, {m['cores']} cores, {m['os']}; Python {m['python']}, "
        f"numpy {m['numpy']}\n"
        f"- generated at commit `{meta['commit'][:12]}` ({meta['commit_subject']}); {tree}\n"
        f"- started {meta['started']}; whole run {meta['total_s']:.0f} s "
        f"({', '.join(f'{k} {v:.0f} s' for k, v in meta['durations_s'].items())}); settings "
        f"`{meta['settings']['name']}`\n"
        f"- load average (1, 5, 15 min) at start {meta['load_average_start']}, at end "
        f"{meta['load_average_end']}: the machine is shared, so read the ratios to the "
        "same-run baseline (a 64x64 numpy SVD, `sparring.bench.stats.baseline_s`) across runs, "
        "not the "
        "raw times\n"
    )


def search(s: R, png: str) -> str:
    rows = [[n, _n(v["clips"]), _n(v["poses"]), _n(v["clusters"]),
             _n(v["clustered"]["p50_ms"]), _n(v["clustered"]["p99_ms"]),
             _n(v["exhaustive"]["p50_ms"]), _n(v["exhaustive"]["p99_ms"]),
             _n(v["speedup_p50"]), _pc(v["within_5pc"]), _pc(v["gap_p50"]), _pc(v["gap_max"]),
             _ratio(v["clustered"]["p50_ms"], s["baseline"], "ms"),
             f"{v['clustered']['runs']} / {v['exhaustive']['runs']}", _n(v["build_s"], " s")]
            for n, v in s["sizes"].items()]  # fmt: skip
    head = ["library", "clips", "poses", "clusters", "clustered p50 ms", "p99 ms",
            "exhaustive p50 ms", "p99 ms", "speed-up p50", "within 5 %", "gap p50", "gap max",
            "clustered / baseline", "runs (cl. / exh.)", "build"]  # fmt: skip
    return (
        f"![search]({png})\n\n"
        + _table(head, rows)
        + f"\nPaper: {_n(s['paper_s'] * 1e3)} ms per search (16 clips, Pentium 4). "
        f"Targets set by the search issue: {s['targets']}. Larger libraries are perturbed, "
        "mirrored, time-warped copies of the built-in clips (`sparring.bench.search_synth`).\n"
    )


def accuracy(acc: R, pngs: dict[str, str]) -> str:
    g = acc["grid"]
    s = acc["summary"]["adapted"]
    text = (
        f"Grid per character and order: heights {g['heights_m']} m x distances "
        f"{g['band_share']} of the character's height (the striking band the fighter keeps) x "
        f"azimuths {g['angles_deg']} deg, in the root frame of a fighter in guard at the origin "
        f"facing +Z; {s['targets']} targets in all. Error = strike point (forward kinematics of "
        'the produced motion) to target at the contact frame. "Reachable" = within the '
        f"stretched limb's length x {g['reach_share']} of its shoulder or hip in guard "
        f"({s['reachable_targets']} targets), an envelope the solver does not define.\n\n"
        f"- share of reachable targets hit within 1 cm: **{_pc(s['hit_within_1cm_reachable'])}**;"
        f" of all targets: {_pc(s['hit_within_1cm_all'])}\n"
        f"- error p50 {_n(s['error_p50_m'] * 100)} cm, p99 {_n(s['error_p99_m'] * 100)} cm\n"
        f"- support-foot drift p50 {_n(s['drift_p50_m'] * 1000)} mm, p99 "
        f"{_n(s['drift_p99_m'] * 1000)} mm, max {_n(s['drift_max_m'] * 1000)} mm\n"
        f"- mean jerk: adapted {_n(s['jerk_mean'])} m/s^3 against the source clip's "
        f"{_n(s['jerk_source_mean'])} m/s^3 (actor, same frames); per-target ratio p50 "
        f"{_n(s['jerk_ratio_p50'])}\n\n"
    )
    per = []
    for name in dict.fromkeys(c["character"] for c in acc["cells"]):
        cells = [c for c in acc["cells"] if c["character"] == name]
        for c in cells:
            err = [e for plane in c["variants"]["adapted"]["error_m"] for row in plane for e in row]
            reach = [x for plane in c["reach"] for row in plane for x in row]
            hit = [e < g["hit_m"] for e in err]
            hr = [h for h, r in zip(hit, reach, strict=True) if r]
            per.append([name, c["order"], _pc(sum(hit) / len(hit)),
                        _pc(sum(hr) / len(hr) if hr else float("nan")), _n(len(hr)),
                        _n(max(err) * 100, " cm")])  # fmt: skip
    text += _table(["character", "order", "hit within 1 cm (all)", "(reachable)", "reachable",
                    "worst error"], per)  # fmt: skip
    heat = "\n".join(f"![{k[5:]}]({v})" for k, v in pngs.items() if k.startswith("heat:"))
    return text + "\n" + heat + "\n"


def variants(acc: R, png: str) -> str:
    rows = []
    for v, label in VARIANT_LABELS.items():
        s = acc["summary"][v]
        rows.append([label, _pc(s["hit_within_1cm_reachable"]), _pc(s["hit_within_1cm_all"]),
                     _n(s["error_p50_m"] * 100, " cm"), _n(s["error_p99_m"] * 100, " cm"),
                     _n(s["drift_p99_m"] * 1000, " mm"), _n(s["drift_max_m"] * 1000, " mm"),
                     _n(s["jerk_ratio_p50"]), _n(s["raw_miss_p50_m"] * 100, " cm"),
                     _pc(s["choice_differs"])])  # fmt: skip
    head = ["pipeline", "hit <= 1 cm (reachable)", "(all)", "error p50", "error p99",
            "drift p99", "drift max", "jerk / source p50", "chosen clip's miss before "
            "solving p50", "clip choice differs"]  # fmt: skip
    return _table(head, rows) + f"\n![variants]({png})\n\n" + VARIANTS_NOTE


def server(lat: R, sl: R, pngs: dict[str, str]) -> str:
    rows = []
    for n, row in sl["clients"].items():
        rows.append(
            [
                n,
                *[
                    f"{_n(row[k].get('p50_ms'))} / {_n(row[k].get('p99_ms'))} "
                    f"({row[k].get('runs', 0)})"
                    for k in ("head_to_frame", "order_to_strike", "frame_jitter")
                ],
                f"{_n(row['tick_late_p50_ms'])} / {_n(row['tick_late_p99_ms'])} ({row['ticks']})",
                _n(row["head_to_frame"].get("ratio_to_baseline")),
            ]
        )
    head = ["viewers", "head -> frame ms p50 / p99 (runs)", "order -> strike",
            "frame jitter", "tick lateness", "head->frame / baseline"]  # fmt: skip
    summ = [[k, _n(lat[k].get("p50_ms")), _n(lat[k].get("p99_ms")), _n(lat[k].get("runs")),
             _n(lat[k].get("target_p99_ms")), _n(lat[k].get("meets_target"))]
            for k in ("head_to_frame", "order_to_strike", "tick_lateness",
                      "frame_interval_jitter") if k in lat]  # fmt: skip
    return (f"`sparring bench latency` ({lat['clients']} viewers, {_n(lat['seconds'])} s at "
            f"{_n(lat['rate_hz'])} Hz):\n\n" +
            _table(["measure", "p50 ms", "p99 ms", "runs", "target p99 ms", "met"], summ) +
            f"\nOne fresh server per viewer count ({_n(sl['seconds'])} s each, "
            "`sparring.bench.serverlat`)"
            ":\n\n" + _table(head, rows) +
            f"\n![latency]({pngs['latency']})\n![jitter]({pngs['jitter']})\n")  # fmt: skip


def fighters(f: R, png: str) -> str:
    rows = [[n, _n(v["p50_ms"]), _n(v["p99_ms"]), _pc(v["late_share"]), _n(v["runs"]),
             _n(v["ratio_to_baseline"])] for n, v in f["counts"].items()]  # fmt: skip
    return (f"Largest count measured whose tick p99 stays within the {_n(f['budget_ms'])} ms "
            f"budget: **{f['max_fighters_p99_within_budget']}** fighters.\n\n" +
            _table(["fighters", "tick p50 ms", "p99 ms", "late ticks", "runs",
                    "p50 / baseline"], rows) + f"\n![fighters]({png})\n" +
            _locomotion(f.get("locomotion")))  # fmt: skip


def _locomotion(lo: R | None) -> str:
    if lo is None:  # reports before it was measured
        return ""
    rows = [[n, _n(v["p50_ms"]), _n(v["p99_ms"]), _n(v["target_p99_ms"]),
             "yes" if v["meets_target"] else "no", _n(v["runs"]), _n(v["ratio_to_baseline"])]
            for n, v in lo["counts"].items()]  # fmt: skip
    return ("\nFighters only moving (no orders, no planning beside the tick; "
            "`fighters.locomotion_costs`):\n\n" +
            _table(["fighters", "tick p50 ms", "p99 ms", "target p99 ms", "met", "runs",
                    "p50 / baseline"], rows))  # fmt: skip


def filmstrips(fs: R) -> str:
    out = []
    for o, v in fs.items():
        shown = "; ".join(f"{s['character']} ({s['clip']}): error {_mm(s['error_m'])}"
                          for s in v["shown"])  # fmt: skip
        out.append(f"**{o}**, target {v['target_m']} m: {shown}\n\n![{o}]({v['png']})\n")
    return "\n".join(out)


def headlines(r: dict[str, R]) -> str:
    sizes = list(r["search"]["sizes"].items())
    (n1, s1), (nk, sk) = sizes[0], sizes[-1]
    a, acc, lat, f = r["adapt"], r["accuracy"]["summary"], r["latency"], r["fighters"]
    op = r["order_path"]
    per = a["scale_feet"]["per_character_frame_100_characters"]
    return (
        f"- search: p50 {_n(s1['clustered']['p50_ms'])} ms at {n1} ({s1['clips']} clips), "
        f"{_n(sk['clustered']['p50_ms'])} ms (p99 {_n(sk['clustered']['p99_ms'])} ms) at {nk} "
        f"({sk['clips']} clips), {_pc(sk['within_5pc'])} within 5 % of the optimum; paper "
        f"{_n(r['search']['paper_s'] * 1e3)} ms\n"
        f"- a strike planned in the server: search p50 {_n(op['search']['p50_ms'])} ms + "
        f"adaptation p50 {_n(op['handoff']['p50_ms'])} ms; paper 280 ms + 40 ms\n"
        f"- adaptation: {_n(per['p50_us'])} us per character-frame with 100 characters batched "
        f"(paper 88 us); worst-case solve p50 {_n(a['solve']['unreachable']['p50_us'])} us "
        f"(paper 1240 us)\n"
        f"- accuracy: {_pc(acc['adapted']['hit_within_1cm_reachable'])} of reachable targets hit "
        f"within 1 cm (naive retarget {_pc(acc['naive']['hit_within_1cm_reachable'])}); "
        f"support-foot drift max {_n(acc['adapted']['drift_max_m'] * 1000)} mm (naive "
        f"{_n(acc['naive']['drift_max_m'] * 1000)} mm)\n"
        f"- server: order -> strike p50 {_n(lat['order_to_strike'].get('p50_ms'))} ms, head -> "
        f"frame p50 {_n(lat['head_to_frame'].get('p50_ms'))} ms with {lat['clients']} viewers; "
        f"{f['max_fighters_p99_within_budget']} fighters per 60 Hz tick within budget (p99)\n"
    )


def soak(sk: R, raw: str = "soak.json") -> str:
    load = ", ".join(f"{k} {v}" for k, v in sk["load"].items())
    return (
        f"`sparring bench soak` ({load}), as it prints its figures (raw in {raw}):\n\n"
        f"```\n{sk['table']}\n```\n"
    )


def soak_100(sk: R | None) -> str:
    if sk is None:
        return ""
    return (
        "\nAt issue 14's load, with a probe process (`sparring.bench.hiccup`) ticking beside "
        "the server to show the machine's own stalls over the same window:\n\n"
        + soak(sk, "soak_100.json")
    )


def soak_300(sk: R | None) -> str:
    if sk is None:
        return ""
    head = "\nAnd at 300 viewers (issue 14: p99 within 5 ms there, no bound on the max):\n\n"
    return head + soak(sk, "soak_300.json")


def spar(sp: R | None) -> str:
    if sp is None:
        return "Not measured in this run (`sparring bench spar`).\n"
    return (
        "`sparring bench spar`: a real server against `sparring-replay --synthetic attacker` "
        "(jabs, crosses and hooks at "
        f"{sp['result']['settings']['speed_m_s']:g} m/s over OSC at 120 Hz, thrown from "
        f"{sp['result']['settings'].get('range_m', 'its place')} m), raw in "
        f"spar.json:\n\n```\n{sp['table']}\n```\n"
    )


def following(fo: R | None) -> str:
    if fo is None:
        return "Not measured in this run (`sparring bench follow`).\n"
    res = fo["result"]
    return (
        f"`sparring bench follow`: each character follows the synthetic user (walking, "
        f"circling, dodging) for {res['settings']['seconds']:g} s in simulated time, an order "
        "every 2.5 s, its strikes from each database; read from what the world played with "
        "forward kinematics; band and facing are shares of the time not striking, after the "
        f"first 3 s (raw in following.json):\n\n```\n{fo['table']}\n```\n\n"
        f"![floor paths]({res['pngs']['paths']})\n\n![the fastest turn]({res['pngs']['turn']})\n"
    )


def quality(q: R | None) -> str:
    if q is None:
        return "Not measured in this run (`bench.quality`).\n"
    res = q["result"]
    films = "\n\n".join(f"![worst on {db}](quality_{db}.png)" for db in res)
    return (
        "Every character x every order x three comfortable targets (head-high, chest-high, "
        "a body strike), as `sparring strike` produces them from the built-in library and "
        "from databases built from ../shared/mocap/accad-male2 and bandai-namco-1 "
        "(mirrored), read back from their BVH text; per character the worst strike of the "
        "grid; beside them the naive retarget (the library's chosen clip, its joint angles "
        "copied) and the source clips themselves. A strike whose best clip misses a target "
        "is played from the search's next clip (`adapt.fallback`, up to 4 clips), or "
        "refused with its reasons; the counts show how many of the search's first choices "
        "missed each target. The same targets are asserted by "
        "tests/quality/test_pipeline_quality.py (raw in quality.json):"
        f"\n\n```\n{q['table']}\n```\n\nThe worst strike of each database (side, then "
        f"front), from 0.5 s before its contact to 0.5 s after:\n\n{films}\n"
    )


NOTES = """- The paper's search ran in a separate process and handed the motion over as a BVH file
  on disk (most of its 40 ms); here the search runs in the planning thread and the hand-off
  is in memory, so "order -> search starts" is a thread hand-off and "motion hand-off" is
  the planner's adaptation time (encode, feet, solve, local rotations).
- Accuracy, drift and jerk are not timings: they do not depend on the machine.
- Timings come from one run on a shared 2-core machine; their p99 moves with the other
  work on it. The ratio to the same-run baseline is the figure to compare across runs.
- Regenerate with `make bench` after any change that moves a figure; `sparring bench
  report` redraws the plots and this file from the JSON without measuring.
"""


def report(r: dict[str, R], pngs: dict[str, str]) -> str:
    meta = r["meta"]
    parts = [
        "# Sparring: the paper's figures beside ours\n",
        "Generated by `make bench` (`sparring bench all`); every number below is read from "
        "the JSON files beside this report, written by the same run. Medians (p50) and p99, "
        "with the number of runs and the ratio of the median to a baseline timed in the same "
        "run.\n",
        machine(meta),
        "**Headlines**\n",
        headlines(r),
        "## 1. The paper's table, row by row\n", paper_table(r),
        f"\n![adaptation costs]({pngs['adapt']})\n",
        "## 2. Search: time against library size, optimality gap\n", search(r["search"],
                                                                        pngs["search"]),
        "## 3. Accuracy over a grid of targets\n", accuracy(r["accuracy"], pngs),
        "## 4. What the design buys\n", variants(r["accuracy"], pngs["variants"]),
        "## 5. The server: latency and jitter\n", server(r["latency"], r["serverlat"], pngs),
        "## 6. Fighters per tick at 60 Hz\n", fighters(r["fighters"], pngs["fighters"]),
        "## 7. Filmstrips\n", filmstrips(r["filmstrip"]),
        "## 8. Soak\n", soak(r["soak"]), soak_100(r.get("soak_100")),
        soak_300(r.get("soak_300")),
        "## 9. The user strikes back\n", spar(r.get("spar")),
        "## 10. Following the user\n", following(r.get("following")),
        "## 11. Motion quality of every strike\n", quality(r.get("quality")),
        "## 12. Notes\n", NOTES,
    ]  # fmt: skip
    return "\n".join(parts)
