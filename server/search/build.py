"""Building a search database from clips: boxes, clusters, links (paper 3.2.1-3.2.2)."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.search import cluster, features
from sparring.server.search.clips import ClipFeatures
from sparring.server.search.database import ClipInfo, Database

log = logging.getLogger(__name__)
F64 = NDArray[np.float64]


@dataclass(frozen=True)
class BuildConfig:
    """Offline build settings.

    Attributes:
        n_clusters: k of k-means (None: about sqrt of the pose count).
        n_similar: ``similar`` links kept per leaf.
        link_clusters: how many neighbouring clusters a leaf's links may reach into.
        seed: k-means seed (builds are reproducible).
    """

    n_clusters: int | None = None
    n_similar: int = 4
    link_clusters: int = 3
    seed: int = 0


#: Padding of the hit table beyond a clip's end: far from any target, metres.
FAR_M = 1.0e4


def pose_boxes(clip: ClipFeatures) -> F64:
    """``(S, 2, 3)``: per start frame s, the box of the hit path from s on, in s's root frame."""
    a, s, stop = clip.first_start, clip.n_starts, clip.hit_stop
    if s == 0:
        return np.zeros((0, 2, 3))
    path = clip.strike_m[a:stop]
    local = features.in_root_frame(np.broadcast_to(path, (s, *path.shape)), clip.roots[a : a + s])
    later = np.arange(len(path))[None, :] >= np.arange(s)[:, None]
    lo = np.where(later[..., None], local, np.inf).min(axis=1)
    hi = np.where(later[..., None], local, -np.inf).max(axis=1)
    return np.stack((lo, hi), axis=1)


def _union(boxes: F64) -> F64:
    if not len(boxes):
        return np.stack((np.full(3, np.inf), np.full(3, -np.inf)))  # holds nothing
    return np.stack((boxes[:, 0].min(0), boxes[:, 1].max(0)))


def hit_table(clips: Sequence[ClipFeatures]) -> NDArray[np.float32]:
    """``(C, L, 3)`` each clip's path from its first start frame to its hit stop, padded."""
    width = max(1, max(c.hit_stop - c.first_start for c in clips))
    table = np.full((len(clips), width, 3), FAR_M, dtype=np.float32)
    for i, c in enumerate(clips):
        table[i, : c.hit_stop - c.first_start] = c.strike_m[c.first_start : c.hit_stop]
    return table


def clip_info(clip: ClipFeatures) -> ClipInfo:
    """What the file header keeps of a clip: its annotation, a defence's too."""
    defence = asdict(clip.defence) if clip.defence else {}
    return ClipInfo(
        clip.name, clip.kind, clip.side, clip.strike_joint, clip.contact_frame, **defence
    )


def _clip_arrays(clips: Sequence[ClipFeatures]) -> dict[str, NDArray[np.generic]]:
    starts = np.array([c.n_starts for c in clips])
    boxes = [pose_boxes(c) for c in clips]
    return {
        "clip_order": np.array([c.order for c in clips], dtype=np.int64),
        "clip_first": np.array([c.first_start for c in clips], dtype=np.int64),
        "clip_frames": np.array([c.n_frames for c in clips], dtype=np.int64),
        "clip_box_m": np.stack([_union(b) for b in boxes]).astype(np.float32),
        "hit_path_m": hit_table(clips),
        "pose_clip": np.repeat(np.arange(len(clips)), starts).astype(np.int32),
        "pose_frame": np.concatenate([c.first_start + np.arange(c.n_starts) for c in clips]).astype(
            np.int32
        ),
        "pose_root": np.concatenate(
            [c.roots[c.first_start : c.first_start + c.n_starts] for c in clips]
        ),
        "pose_box_m": np.concatenate(boxes).astype(np.float32),
        "poses": np.concatenate(
            [c.poses[c.first_start : c.first_start + c.n_starts] for c in clips]
        ).astype(np.float32),
    }


def build(
    clips: Sequence[ClipFeatures],
    actor_height_m: float,
    config: BuildConfig = BuildConfig(),
    progress: cluster.Progress | None = None,
) -> Database:
    """The search database of ``clips`` (all on the actor of height ``actor_height_m``)."""
    if not clips:
        raise ValueError("no clips to build a database from")
    if not any(c.order >= 0 for c in clips):
        kinds = sorted({c.kind for c in clips})
        raise ValueError(
            f"none of the {len(clips)} clips is an annotated kick or punch (only "
            f"{', '.join(kinds)}): the search needs strikes (add a folder that has some)"
        )
    arrays = _clip_arrays(clips)
    w = features.FEATURE_WEIGHTS / features.FEATURE_WEIGHTS.sum()
    aligned = cluster.procrustes(arrays["poses"].astype(np.float64), w)
    flat = (aligned * np.sqrt(w)[None, :, None]).reshape(len(aligned), -1).astype(np.float32)
    k = config.n_clusters or cluster.default_clusters(len(flat))
    if progress:
        progress("k-means", 0.0)
    centres, labels = cluster.kmeans(flat, k, config.seed)
    order = arrays["clip_order"][arrays["pose_clip"]]
    ptr, leaves = cluster.groups(labels, order, len(centres))
    links = cluster.similar_links(
        flat,
        ptr,
        leaves,
        arrays["pose_clip"].astype(np.int32),
        centres,
        config.n_similar,
        config.link_clusters,
        progress,
    )
    log.info("built %d clips, %d poses, %d clusters", len(clips), len(flat), len(centres))
    db = Database(
        actor_height_m=float(actor_height_m),
        clips=tuple(clip_info(c) for c in clips),
        weights=w,
        centroids=(centres.reshape(len(centres), -1, 3) / np.sqrt(w)[None, :, None]).astype(
            np.float32
        ),
        group_ptr=ptr,
        group_leaves=leaves,
        similar=links,
        **arrays,  # type: ignore[arg-type]
    )
    _ = db.index  # the query layout now, not on the first query
    return db
