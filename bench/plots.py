"""The report's plots (matplotlib, Agg: no display), each drawn from the raw JSON only."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import NullFormatter

VARIANT_LABELS = {"adapted": "this pipeline", "no_eq1": "search without eq. 1",
                  "naive": "naive retarget"}  # fmt: skip


def _save(fig: Figure, path: Path) -> str:
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path.name


def _cdf(ax: Axes, samples: list[float], label: str) -> None:
    x = np.sort(np.asarray(samples, dtype=float))
    if x.size:
        ax.step(x, np.arange(1, x.size + 1) / x.size, where="post", label=f"{label} (n={x.size})")


def search_scaling(r: dict[str, Any], path: Path) -> str:
    """Query time against library size (log-log) and the optimality gap."""
    sizes = list(r["sizes"].values())
    clips = np.array([s["clips"] for s in sizes])
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.6))
    for key, colour in (("clustered", "tab:blue"), ("exhaustive", "tab:orange")):
        p50 = [s[key]["p50_ms"] for s in sizes]
        p99 = [s[key]["p99_ms"] for s in sizes]
        a.loglog(clips, p50, "o-", color=colour, label=f"{key} p50")
        a.loglog(clips, p99, "s--", color=colour, alpha=0.7, label=f"{key} p99")
    a.axhline(r["paper_s"] * 1e3, color="gray", ls=":", label="paper: 280 ms (16 clips)")
    a.set_xlabel("clips in the library")
    a.set_ylabel("query time (ms)")
    a.set_title("search time against library size")
    a.grid(which="both", alpha=0.3)
    a.legend(fontsize=8)
    names = list(r["sizes"])
    x = np.arange(len(names))
    b.bar(x - 0.2, [s["within_5pc"] * 100 for s in sizes], 0.4, label="queries within 5 % (%)")
    b.set_ylabel("clustered within 5 % of the exhaustive optimum (%)")
    b.set_ylim(0, 105)
    c = b.twinx()
    c.plot(x, [s["gap_p50"] * 100 for s in sizes], "o-", color="tab:red", label="gap p50 (%)")
    c.plot(x, [s["gap_max"] * 100 for s in sizes], "s--", color="tab:purple", label="gap max (%)")
    c.set_ylabel("cost gap to the optimum (%)")
    b.set_xticks(x, [f"{n}\n{s['clips']} clips" for n, s in zip(names, sizes, strict=True)])
    b.set_title("optimality gap of the clustered search")
    b.legend(loc="center left", fontsize=8)
    c.legend(loc="center right", fontsize=8)
    return _save(fig, path)


def accuracy_heatmap(cells: list[dict[str, Any]], grid: dict[str, Any], path: Path) -> str:
    """One character: error at contact per order, worst over the angles, in cm."""
    fig, axes = plt.subplots(1, len(cells), figsize=(3.6 * len(cells) + 1, 4.2), squeeze=False)
    vmax = 20.0
    im: Any = None
    for ax, c in zip(axes[0], cells, strict=True):
        err = np.asarray(c["variants"]["adapted"]["error_m"]).max(axis=2) * 100
        reach = np.asarray(c["reach"], dtype=bool).any(axis=2).reshape(err.shape)
        im = ax.imshow(err, origin="lower", cmap="magma_r", vmin=0, vmax=vmax, aspect="auto")
        for (i, j), e in np.ndenumerate(err):
            ax.text(j, i, f"{e:.1f}" if e >= 0.05 else "0", ha="center", va="center",
                    fontsize=7, color="white" if e > vmax / 2 else "black")  # fmt: skip
            if reach[i, j]:
                ax.add_patch(Rectangle((j - 0.46, i - 0.46), 0.92, 0.92, fill=False,
                                       ec="tab:green", lw=1.6))  # fmt: skip
        d = np.array(grid["band_share"]) * c["height_m"]
        ax.set_xticks(range(len(d)), [f"{x:.2f}" for x in d], fontsize=7)
        ax.set_yticks(range(len(grid["heights_m"])), [f"{h:.2f}" for h in grid["heights_m"]],
                      fontsize=7)  # fmt: skip
        ax.set_xlabel("distance ahead (m)")
        ax.set_title(c["order"], fontsize=10)
    axes[0][0].set_ylabel("target height (m)")
    assert im is not None
    fig.colorbar(im, ax=axes[0].tolist(), label="error at contact, worst over angles (cm)")
    c0 = cells[0]
    fig.suptitle(
        f"{c0['character']} ({c0['height_m']:.2f} m): strike-point error at contact; "
        "green box = within the stretched limb's reach (some angle)",
        fontsize=10,
    )
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return path.name


def variants(acc: dict[str, Any], path: Path) -> str:
    """Error and support-foot drift distributions for the three pipelines."""
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(15, 4.4))
    for v, label in VARIANT_LABELS.items():
        err = np.concatenate([np.ravel(x["variants"][v]["error_m"]) for x in acc["cells"]])
        drift = np.concatenate([np.ravel(x["variants"][v]["drift_m"]) for x in acc["cells"]])
        jr = np.concatenate([np.ravel(x["variants"][v]["jerk"]) / np.ravel(
            x["variants"][v]["jerk_source"]) for x in acc["cells"]])  # fmt: skip
        _cdf(a, list(np.maximum(err, 1e-5) * 100), label)
        _cdf(b, list(np.maximum(drift, 1e-5) * 100), label)
        _cdf(c, list(jr[np.isfinite(jr)]), label)
    a.axvline(1.0, color="gray", ls=":", label="1 cm")
    for ax, title, unit in ((a, "strike-point error at contact", "cm, log"),
                            (b, "support-foot drift during the strike", "cm, log"),
                            (c, "mean jerk, adapted / source clip", "ratio")):  # fmt: skip
        ax.set_title(title)
        ax.set_xlabel(unit)
        ax.set_ylabel("share of targets")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    a.set_xscale("log")
    b.set_xscale("log")
    return _save(fig, path)


def latency_cdfs(lat: dict[str, Any], path: Path) -> str:
    """Head -> frame and order -> strike distributions per viewer count."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.4))
    for n, row in lat["clients"].items():
        _cdf(a, row["head_to_frame"]["samples_ms"], f"{n} viewers")
        _cdf(b, row["order_to_strike"]["samples_ms"], f"{n} viewers")
    a.set_title("head sample (OSC) -> first frame showing it")
    b.set_title("order (POST) -> first striking frame")
    b.axvline(323, color="gray", ls=":", label="paper: about 323 ms")
    for ax in (a, b):
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())  # narrow decades: no crowded labels
        ax.set_xlabel("ms (log)")
        ax.set_ylabel("share of samples")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, path)


def jitter(lat: dict[str, Any], path: Path) -> str:
    """Frame interval jitter at a viewer (CDF) and the server's tick lateness."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.4))
    names = list(lat["clients"])
    for n in names:
        _cdf(a, lat["clients"][n]["frame_jitter"]["samples_ms"], f"{n} viewers")
    a.set_xscale("symlog", linthresh=0.1)
    a.set_xlabel("|frame interval - 1/60 s| (ms)")
    a.set_ylabel("share of frames")
    a.set_title("frame arrival jitter at a viewer")
    x = np.arange(len(names))
    for k, (key, label) in enumerate((("tick_late_p50_ms", "p50"), ("tick_late_p99_ms", "p99"))):
        b.bar(x + (k - 0.5) * 0.4, [lat["clients"][n][key] for n in names], 0.4, label=label)
    b.set_xticks(x, [f"{n} viewers" for n in names])
    b.set_ylabel("tick lateness (ms)")
    b.set_title("server tick lateness (its own deadlines)")
    for ax in (a, b):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, path)


def fighters(r: dict[str, Any], path: Path) -> str:
    """World tick wall time against the number of fighters, 60 Hz budget."""
    n = np.array([int(k) for k in r["counts"]])
    fig, ax = plt.subplots(figsize=(7, 4.4))
    ax.loglog(n, [v["p50_ms"] for v in r["counts"].values()], "o-", label="tick p50")
    ax.loglog(n, [v["p99_ms"] for v in r["counts"].values()], "s--", label="tick p99")
    ax.axhline(r["budget_ms"], color="red", ls=":", label="60 Hz budget (16.7 ms)")
    ax.set_xlabel("fighters in the world")
    ax.set_ylabel("tick wall time (ms)")
    ax.set_title("one world tick against the number of fighters")
    ax.grid(which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def adapt_vs_paper(r: dict[str, Any], path: Path) -> str:
    """The adaptation's per-call costs beside the paper's 88 / 515 / 1240 us (log)."""
    sf = r["scale_feet"]
    rows = [("scale + feet\n(per frame, clip)", sf["per_frame_in_clip"]),
            ("scale + feet\n(100 characters)", sf["per_character_frame_100_characters"]),
            ("limb only", r["solve"]["limb_only"]), ("3 body parts", r["solve"]["three_parts"]),
            ("unreachable", r["solve"]["unreachable"])]  # fmt: skip
    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(10, 4.4))
    ax.bar(x - 0.27, [f["p50_us"] for _, f in rows], 0.27, label="ours p50")
    ax.bar(x, [f["p99_us"] for _, f in rows], 0.27, label="ours p99")
    ax.bar(x + 0.27, [f["paper_us"] for _, f in rows], 0.27, label="paper (Pentium 4)")
    ax.set_yscale("log")
    ax.set_xticks(x, [n for n, _ in rows], fontsize=8)
    ax.set_ylabel("us")
    ax.set_title("adaptation costs beside the paper's")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)
