"""Where a database's clips come from: the built-in library or a folder of BVH files.

A folder may hold any skeleton convention and length unit (``units.guess_scale``);
clips missing from the annotations file are annotated from the motion itself
(``sparring.server.library.annotate``), and each clip's facing is estimated
(``features.estimate_facing``). The actor's height is the median of the clips'.

``collect`` also keeps each source file's bytes (``store``), so the database file
holds its clips, and can add a mirrored copy of every one-sided clip (a right kick
gives a left one, ``<clip>~mirror``), mirrored across the clip's sagittal plane: the
plane along its facing through the floor under its pelvis at its first start frame.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sparring.server.library import annotate
from sparring.server.motion import mirror, units
from sparring.server.motion.motion import Motion
from sparring.server.search import clips as clipmod
from sparring.server.search import store
from sparring.server.search.clips import ClipFeatures, DefenceInfo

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
    return dict(annotate.annotate(motion).to_dict())


def defence_of(ann: dict[str, Any]) -> DefenceInfo | None:
    """A defence annotation's fields (None if the clip is not a defence)."""
    if ann.get("type") != "defence":
        return None
    cover, joint = int(ann["cover_frame"]), ann.get("block_joint")
    return DefenceInfo(str(ann["defence"]), str(ann["zone"]), joint and str(joint), cover)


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
        facing_rad=facing_rad, defence=defence_of(ann),
    )  # fmt: skip
    return clip, height


@dataclass(frozen=True)
class Item:
    """One clip to read: its file, the annotation if one is given (None: automatic), the
    facing yaw if known (None: estimated) and the annotated support joint (None: detected)."""

    file: store.SourceFile
    data: bytes
    ann: dict[str, Any] | None = None
    facing_rad: float | None = None
    support_joint: str | None = None

    @property
    def name(self) -> str:
        return Path(self.file.name).stem


@dataclass(frozen=True, eq=False)
class Collected:
    """The clips' search features, the actor's height, and the store of their sources."""

    clips: list[ClipFeatures]
    actor_height_m: float
    store: store.ClipStore


def _mirrored(
    item: Item, index: int, motion: Motion, ann: dict[str, Any], clip: ClipFeatures
) -> tuple[ClipFeatures, store.ClipSource]:
    """The mirrored copy of a one-sided clip: across its sagittal plane at its first start."""
    root = clip.roots[clip.first_start]
    plane = mirror.Plane(float(root[0]), (float(root[1]), float(root[2])))
    partners = mirror.partner_names(motion.skeleton)
    name = item.name + store.MIRROR_SUFFIX
    copy, _ = features_of(
        mirror.mirror(motion, plane), name, annotate.mirrored(ann, partners), plane.facing_rad
    )
    support = partners.get(item.support_joint or "", None)
    return copy, store.ClipSource(name, index, support, plane)


def collect(
    items: Sequence[Item], mirrored: bool = False, progress: Progress | None = None
) -> Collected:
    """Features and sources of ``items`` (``mirrored``: and of mirrored copies of their
    one-sided clips, named ``<clip>~mirror``)."""
    out, heights, sources = [], [], []
    for i, item in enumerate(items):
        motion = store.parse_source(item.file, item.data)
        ann = item.ann or _auto(motion)
        clip, h = features_of(motion, item.name, ann, item.facing_rad)
        out.append(clip)
        heights.append(h)
        sources.append(store.ClipSource(item.name, i, item.support_joint))
        if mirrored and annotate.one_sided(ann):
            copy, source = _mirrored(item, i, motion, ann, clip)
            out.append(copy)
            sources.append(source)
        if progress:
            progress("clips", (i + 1) / len(items))
    st = store.from_sources(((it.file, it.data) for it in items), sources)
    return Collected(out, float(np.median(heights)), st)


def folder_items(folder: str | Path, annotations: str | Path | None = None) -> list[Item]:
    """Every ``*.bvh`` of ``folder`` (units guessed per file), annotated from the file
    ``annotations`` where it has the clip."""
    paths = sorted(Path(folder).glob("*.bvh"))
    if not paths:
        raise ValueError(f"{folder}: no BVH files")
    anns = read_annotations(annotations)
    items = []
    for p in paths:
        data = p.read_bytes()
        scale = units.guess_scale(units.header_skeleton(data.decode("utf-8"), str(p)))
        items.append(
            Item(store.SourceFile(p.name, store.sha256(data), scale), data, anns.get(p.stem))
        )
    return items


def folders_items(
    folders: Sequence[str | Path], annotations: str | Path | None = None
) -> list[Item]:
    """``folder_items`` of every folder in turn (ValueError naming a file name that two of
    them hold: a clip is named by its file)."""
    items = [item for folder in folders for item in folder_items(folder, annotations)]
    names = [item.file.name for item in items]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"{', '.join(twice)}: in more than one folder (clips are named by file)")
    return items


def library_items() -> list[Item]:
    """The built-in library (server/library/catalog.py), authored facing +Z (yaw 0)."""
    from sparring.server.library import catalog

    items = []
    for info in catalog.load_catalog():
        data = catalog.clip_bytes(info.name)
        f = store.SourceFile(f"{info.name}.bvh", store.sha256(data), 1.0)
        items.append(Item(f, data, _info_dict(info), 0.0, info.support_joint))
    return items


def from_folder(
    folder: str | Path, annotations: str | Path | None = None, progress: Progress | None = None
) -> tuple[list[ClipFeatures], float]:
    """Every ``*.bvh`` of ``folder`` (units guessed per file), and the actor height."""
    c = collect(folder_items(folder, annotations), progress=progress)
    return c.clips, c.actor_height_m


def from_library(progress: Progress | None = None) -> tuple[list[ClipFeatures], float]:
    """The built-in library's clips and its actor's height."""
    c = collect(library_items(), progress=progress)
    return c.clips, c.actor_height_m


_INFO_KEYS = (
    *("type", "side", "strike_joint", "contact_frame", "actor_height_m"),
    *("defence", "zone", "block_joint", "cover_frame"),
)


def _info_dict(info: Any) -> dict[str, Any]:
    return {k: getattr(info, k, None) for k in _INFO_KEYS}
