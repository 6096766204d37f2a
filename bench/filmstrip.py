"""Filmstrips: one PNG per order, the adapted strike on two very different characters.

Each strike comes from ``sparring strike``'s pipeline (``accuracy.strike``: search,
then ``offline.run``) towards the same target, in the root frame of a fighter at the
origin facing +Z. Rows are the characters; columns are frames from the strike's start
to its contact and one after, seen from the fighter's right (+Z to the right, +Y up),
then the contact frame from the front (the viewer facing the fighter, so its left
limb is on the viewer's right). Bones are thick lines (the fighter's left limbs blue,
right orange, trunk grey), joints dots, the target a red star, the strike point's path
a thin dashed line. Orthographic views share one scale so the sizes compare.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from numpy.typing import NDArray

from sparring.bench import accuracy
from sparring.server.adapt import offline
from sparring.server.motion import characters, kinematics

F64 = NDArray[np.float64]
PAIR = ("kid", "giant")
TARGETS_M = {
    "punch-left": (0.1, 1.25, 0.5), "punch-right": (-0.1, 1.25, 0.5),
    "kick-left": (0.1, 1.1, 0.75), "kick-right": (-0.1, 1.1, 0.75),
}  # fmt: skip
SIDE_COLOURS = {"Left": "tab:blue", "Right": "tab:orange"}
N_SIDE = 6


def _colour(name: str) -> str:
    return next((c for k, c in SIDE_COLOURS.items() if name.startswith(k)), "dimgray")


def draw_bones(ax: Axes, gpos: F64, parents: NDArray[np.int64], names: tuple[str, ...],
          axes: tuple[int, int]) -> None:  # fmt: skip
    h, v = axes
    for j, p in enumerate(parents):
        if p >= 0:
            ax.plot(gpos[[p, j], h], gpos[[p, j], v], color=_colour(names[j]), lw=3.2,
                    solid_capstyle="round", zorder=2)  # fmt: skip
    ax.scatter(gpos[:, h], gpos[:, v], s=9, color="black", zorder=3)


def _frames(result: offline.Result) -> list[int]:
    first = offline.LEAD_FRAMES
    last = min(result.motion.n_frames - 1, first + result.strike.lrot.shape[0] - 1)
    before = np.linspace(first, result.contact_frame, N_SIDE - 1).round().astype(int)
    after = min(last, result.contact_frame + (last - result.contact_frame) // 2)
    return [*before.tolist(), int(after)]


def strike_views(order: str, names: tuple[str, str] = PAIR) -> list[dict[str, Any]]:
    """Per character: world joint positions per frame, frames shown, contact, error."""
    lib = characters.library()
    target = np.array(TARGETS_M[order])
    out = []
    for name in names:
        ch = lib[name]
        result, res = accuracy.strike(ch, order, target)
        m = result.motion
        _, g = kinematics.forward(m.skeleton, m.lrot, m.lpos_m)
        eff = m.skeleton.index(ch.strike_joint(order))
        out.append({
            "character": ch, "clip": res.clip, "gpos": g, "frames": _frames(result),
            "contact": result.contact_frame, "effector": eff, "skeleton": m.skeleton,
            "dt_s": m.frame_time_s,
            "error_m": float(np.linalg.norm(g[result.contact_frame, eff] - target)),
        })  # fmt: skip
    return out


def render(order: str, path: Path, names: tuple[str, str] = PAIR) -> dict[str, Any]:
    """Draw the filmstrip PNG for ``order``; returns what it shows (for the report)."""
    views = strike_views(order, names)
    target = np.array(TARGETS_M[order])
    fig, grid = plt.subplots(len(views), N_SIDE + 1, figsize=(2.3 * (N_SIDE + 1), 3.4 * len(views)),
                             sharey=True, squeeze=False)  # fmt: skip
    for row, v in zip(grid, views, strict=True):
        g, skel, c, eff = v["gpos"], v["skeleton"], v["contact"], v["effector"]
        for k, (ax, f) in enumerate(zip(row[:-1], v["frames"], strict=True)):
            draw_bones(ax, g[f], skel.parents, skel.names, (2, 1))
            ax.plot(g[offline.LEAD_FRAMES : f + 1, eff, 2], g[offline.LEAD_FRAMES : f + 1, eff, 1],
                    "--", color="tab:red", lw=0.8)  # fmt: skip
            ax.plot(target[2], target[1], "*", color="red", ms=14, mec="black", zorder=4)
            t_ms = (f - c) * v["dt_s"] * 1e3
            ax.set_title("contact" if f == c else f"{t_ms:+.0f} ms", fontsize=9)
            ax.set_xlim(-0.7, 1.3)
            if k == 0:
                ax.set_ylabel(f"{v['character'].name} ({v['character'].height_m:.2f} m)\n"
                              f"{v['clip']}\nY (m)", fontsize=9)  # fmt: skip
        front = row[-1]
        draw_bones(front, g[c], skel.parents, skel.names, (0, 1))
        front.plot(target[0], target[1], "*", color="red", ms=14, mec="black", zorder=4)
        front.set_xlim(-1.0, 1.0)
        front.set_title(f"front, contact: error {v['error_m'] * 1e3:.1f} mm", fontsize=9)
        for ax in row:
            ax.set_aspect("equal")
            ax.set_ylim(0.0, 2.3)
            ax.grid(alpha=0.3)
            ax.tick_params(labelsize=7)
    for ax in grid[-1][:-1]:
        ax.set_xlabel("Z forward (m)", fontsize=8)
    grid[-1][-1].set_xlabel("X, fighter's left (m)", fontsize=8)
    fig.suptitle(
        f"{order}: target {tuple(TARGETS_M[order])} m (red star); side view from the "
        "fighter's right, then the front; left limbs blue, right orange",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return {"order": order, "target_m": list(TARGETS_M[order]), "png": path.name,
            "shown": [{"character": v["character"].name, "clip": v["clip"],
                       "error_m": v["error_m"]} for v in views]}  # fmt: skip
