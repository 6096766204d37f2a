"""Where a database's clips come from: the built-in library or a folder of BVH files.

A folder may hold any skeleton convention and length unit (``units.guess_scale``);
clips missing from the annotations file are annotated from the motion itself
(``sparring.server.library.annotate``), and each clip's facing is estimated
(``features.estimate_facing``). The actor's height is the median of the clips'.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from sparring.server.motion import bvh, units
from sparring.server.motion.motion import Motion
from sparring.server.search import clips as clipmod
from sparring.server.search.clips import ClipFeatures

log = logging.getLogger(__name__)
Progress = Callable[[str, float], None]


def read_annotations(path: str | Path | None) -> dict[str, dict[str, Any]]:
    """Clip name -> annotation, from ``{name: {...}}`` or ``[{"name": ...}, ...]`` JSON."""
    if path is None:
        return {}
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: cannot read annotations: {exc}") from None
    doc = doc.get("clips", doc) if isinstance(doc, dict) else doc
    if isinstance(doc, list):
        return {str(d["name"]): dict(d) for d in doc}
    if isinstance(doc, dict):
        return {str(k): dict(v) for k, v in doc.items()}
    raise ValueError(f"{path}: annotations must be an object or a list")


def _auto(motion: Motion) -> dict[str, Any]:
    from sparring.server.library import (
        annotate,  # written in parallel; only needed for unannotated clips
    )

    return dict(annotate.annotate(motion).to_dict())


def features_of(
    motion: Motion, name: str, ann: dict[str, Any], facing_rad: float | None = None
) -> tuple[ClipFeatures, float]:
    """A clip's search features and the actor height its annotation gives
    (``facing_rad`` None: the facing is estimated, as for captures)."""
    height = float(ann["actor_height_m"])
    contact = ann.get("contact_frame")
    clip = clipmod.from_motion(
        motion, name=name, kind=str(ann["type"]), side=ann.get("side"),
        strike_joint=str(ann.get("strike_joint") or ""),
        contact_frame=-1 if contact is None else int(contact), actor_height_m=height,
        facing_rad=facing_rad,
    )  # fmt: skip
    return clip, height


def from_motions(
    motions: Iterable[tuple[str, Motion]], annotations: dict[str, dict[str, Any]],
    total: int, progress: Progress | None = None, facing_rad: float | None = None,
) -> tuple[list[ClipFeatures], float]:  # fmt: skip
    """Features of named motions (annotated from ``annotations`` or automatically);
    ``facing_rad``: every clip's facing yaw, None to estimate each."""
    out, heights = [], []
    for i, (name, motion) in enumerate(motions):
        ann = annotations.get(name) or _auto(motion)
        clip, h = features_of(motion, name, ann, facing_rad)
        out.append(clip)
        heights.append(h)
        if progress:
            progress("clips", (i + 1) / total)
    return out, float(np.median(heights))


def from_folder(
    folder: str | Path, annotations: str | Path | None = None, progress: Progress | None = None
) -> tuple[list[ClipFeatures], float]:
    """Every ``*.bvh`` of ``folder`` (units guessed per file), and the actor height."""
    paths = sorted(Path(folder).glob("*.bvh"))
    if not paths:
        raise ValueError(f"{folder}: no BVH files")
    anns = read_annotations(annotations)

    def motions() -> Iterable[tuple[str, Motion]]:
        for p in paths:
            yield p.stem, bvh.read(p, scale=units.guess_scale_file(p))

    return from_motions(motions(), anns, len(paths), progress)


def from_library(progress: Progress | None = None) -> tuple[list[ClipFeatures], float]:
    """The built-in library (server/library/catalog.py) and its actor's height.

    Its clips are authored facing +Z (the behaviour plays them so): facing yaw 0.
    """
    from sparring.server.library import catalog

    infos = list(catalog.load_catalog())
    anns = {i.name: _info_dict(i) for i in infos}
    pairs = ((i.name, catalog.load_motion(i.name)) for i in infos)
    return from_motions(pairs, anns, len(infos), progress, facing_rad=0.0)


def _info_dict(info: Any) -> dict[str, Any]:
    keys = ("type", "side", "strike_joint", "contact_frame", "actor_height_m")
    return {k: getattr(info, k, None) for k in keys}
