"""Measurements of a built clip: strike extension, contact frame, support frames.

"Extension" is how far the strike joint is ahead of the pelvis, horizontally, along
the fighter's facing direction (+Z of the clip's frame, where the fighter faces at
the start): the quantity the library tests bound and the annotations report.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from sparring.server.library.authoring.keyframes import FEET
from sparring.server.library.authoring.solve import contact_weights
from sparring.server.library.authoring.timeline import Timeline
from sparring.server.motion import kinematics
from sparring.server.motion.motion import Motion

Array = NDArray[np.float64]
ACTOR = "library-actor"
ACTOR_HEIGHT_M = 1.75
FORWARD = np.array([0.0, 0.0, 1.0])


def extension_m(motion: Motion, joint: str, pos: Array | None = None) -> Array:
    """``(F,)`` forward horizontal distance of ``joint`` ahead of the Hips, metres."""
    p = kinematics.positions(motion) if pos is None else pos
    return (p[:, motion.skeleton.index(joint)] - p[:, 0]) @ FORWARD


def contact_frame(motion: Motion, joint: str, contact_s: float) -> int:
    """The frame of full extension: the most extended one within 0.15 s of ``contact_s``."""
    ext = extension_m(motion, joint)
    centre = round(contact_s / motion.frame_time_s)
    lo, hi = max(centre - 5, 0), min(centre + 6, motion.n_frames)
    return lo + int(np.argmax(ext[lo:hi]))


def planted_frames(tl: Timeline, foot: str) -> tuple[int, int] | None:
    """First and last frame of the longest run where ``foot`` is fully planted."""
    t: Array = np.arange(tl.n_frames, dtype=np.float64) * tl.frame_time_s
    w = contact_weights(tl.contacts, foot, t)[0] >= 1.0
    best: tuple[int, int] | None = None
    start = None
    for i, on in enumerate([*w.tolist(), False]):
        if on and start is None:
            start = i
        if not on and start is not None:
            if best is None or i - 1 - start > best[1] - best[0]:
                best = (start, i - 1)
            start = None
    return best


def _strike_fields(meta: dict[str, Any], tl: Timeline, motion: Motion) -> dict[str, Any]:
    joint = str(meta["strike_joint"])
    frame = contact_frame(motion, joint, float(meta["contact_s"]))
    pos = kinematics.positions(motion)
    p, hips = pos[frame, motion.skeleton.index(joint)], pos[frame, 0]
    support = str(meta["support_joint"])
    foot = next(f for f in FEET if support.startswith(f))
    frames = planted_frames(tl, foot)
    return {
        "strike_joint": joint,
        "contact_frame": frame,
        "contact_s": round(frame * motion.frame_time_s, 4),
        "strike_height_m": round(float(p[1]), 3),
        "strike_forward_m": round(float(p @ FORWARD), 3),
        "strike_forward_of_pelvis_m": round(float((p - hips) @ FORWARD), 3),
        "support_joint": support,
        "support_frames": list(frames) if frames else None,
    }


def _defence_fields(meta: dict[str, Any], motion: Motion) -> dict[str, Any]:
    """A defence's kind, covered zone, blocking arm and the frame it covers (is in place)."""
    cover = round(float(meta["cover_s"]) / motion.frame_time_s)
    return {
        "strike_joint": None, "contact_frame": None, "support_joint": None,
        "support_frames": None, "defence": meta["defence"], "zone": meta["zone"],
        "block_joint": meta.get("block_joint"), "cover_frame": cover,
        "cover_s": round(cover * motion.frame_time_s, 4),
    }  # fmt: skip


def annotation(name: str, meta: dict[str, Any], tl: Timeline, motion: Motion) -> dict[str, Any]:
    """The annotations.json entry of one clip."""
    entry: dict[str, Any] = {
        "name": name,
        "type": meta["type"],
        "side": meta.get("side"),
        "level": meta.get("level"),
        "direction": meta.get("direction"),
        "description": meta.get("description", ""),
    }
    if meta["type"] in ("kick", "punch"):
        entry.update(_strike_fields(meta, tl, motion))
    elif meta["type"] == "defence":
        entry.update(_defence_fields(meta, motion))
    else:
        entry.update(strike_joint=None, contact_frame=None, support_joint=None, support_frames=None)
    if "step_m" in meta:
        entry["step_m"] = meta["step_m"]
    entry.update(
        loop=bool(meta.get("loop", False)),
        actor=ACTOR,
        actor_height_m=ACTOR_HEIGHT_M,
        frame_time_s=motion.frame_time_s,
        frames=motion.n_frames,
    )
    return entry
