"""Build the motion library: keyframe files -> BVH clips + annotations.json.

``build_library(out_dir)`` reads every ``keyframes/*.json``, samples it at 30 Hz,
mirrors the generated (``mirror_of``) clips from their right-side sources, solves
arms and planted feet, and writes ``<out_dir>/clips/<clip>.bvh`` and
``<out_dir>/annotations.json``. Deterministic: the same data gives the same bytes.
"""

from __future__ import annotations

import json
import logging
from importlib import resources
from pathlib import Path
from typing import Any

from sparring.server.library.authoring import keyframes, measure, solve, timeline
from sparring.server.library.authoring.keyframes import KeyClip
from sparring.server.motion import bvh_write, characters
from sparring.server.motion.mirror import swap_side_name
from sparring.server.motion.motion import Motion
from sparring.server.motion.skeleton import Skeleton

log = logging.getLogger(__name__)
FRAME_TIME_S = 1.0 / 30.0


def library_dir() -> Path:
    return Path(str(resources.files("sparring.server.library")))


def actor_skeleton() -> Skeleton:
    return characters.load(library_dir() / "actor.json").skeleton


def load_keyclips(folder: Path, skel: Skeleton) -> dict[str, KeyClip]:
    """Every keyframe file in ``folder`` by clip name, the guard parsed first."""
    guard = keyframes.load(folder / "guard.json", skel.names, None)
    clips = {"guard": guard}
    for path in sorted(folder.glob("*.json")):
        if path.stem != "guard":
            clip = keyframes.load(path, skel.names, guard)
            clips[clip.name] = clip
    return clips


def clip_timeline(name: str, clips: dict[str, KeyClip]) -> timeline.Timeline:
    """The dense channels of clip ``name`` (mirrored from its source when generated)."""
    clip = clips[name]
    if clip.mirror_of is None:
        return timeline.sample(clip, FRAME_TIME_S)
    guard = clips["guard"]
    source = timeline.sample(clips[clip.mirror_of], FRAME_TIME_S)
    return timeline.mirror(source, keyframes.guard_pose(guard), keyframes.guard_stance(guard))


def clip_meta(name: str, clips: dict[str, KeyClip]) -> dict[str, Any]:
    """Annotation fields of ``name``: its own, or its source's with the side swapped."""
    clip = clips[name]
    if clip.mirror_of is None:
        return dict(clip.meta)
    meta = clip_meta(clip.mirror_of, clips)
    meta.update(clip.meta)
    for key in ("strike_joint", "support_joint", "block_joint"):
        if meta.get(key):
            meta[key] = swap_side_name(meta[key])
    return meta


def build_clip(
    name: str, clips: dict[str, KeyClip], skel: Skeleton
) -> tuple[Motion, dict[str, Any]]:
    """One clip's motion and its annotation entry."""
    tl = clip_timeline(name, clips)
    motion, residual = solve.solve(skel, tl)
    worst = max(residual.values())
    if worst > 1e-6:
        log.warning("%s: IK residual up to %.4f m (%s)", name, worst, residual)
    return motion, measure.annotation(name, clip_meta(name, clips), tl, motion)


def build_library(
    out_dir: str | Path, keyframe_dir: str | Path | None = None
) -> list[dict[str, Any]]:
    """Regenerate every clip into ``out_dir/clips`` and ``out_dir/annotations.json``."""
    out = Path(out_dir)
    (out / "clips").mkdir(parents=True, exist_ok=True)
    skel = actor_skeleton()
    clips = load_keyclips(Path(keyframe_dir) if keyframe_dir else library_dir() / "keyframes", skel)
    entries = []
    for name in sorted(clips):
        motion, entry = build_clip(name, clips, skel)
        bvh_write.write(out / "clips" / f"{name}.bvh", motion)
        entries.append(entry)
    text = json.dumps({"clips": entries}, indent=2) + "\n"
    (out / "annotations.json").write_text(text, encoding="utf-8")
    return entries
