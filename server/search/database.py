"""The search database: figure 6's hierarchy as flat numpy arrays.

Levels: clusters (k-means centroids) -> their poses (leaves, grouped per strike order
so the order filter is a slice) -> each leaf's ``similar`` links to near poses of
other clips. Beside them: each clip's strike-point path and bounding box, and each
pose's root frame and the box of the path that remains after it.

Shapes: C clips, N poses, P feature points,
K clusters, O = len(ORDERS), L hit-path frames per clip.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from sparring.server.search import bank
from sparring.server.search.clips import ORDERS

if TYPE_CHECKING:
    from sparring.server.search.index import SearchIndex

I64 = NDArray[np.int64]
I32 = NDArray[np.int32]
F32 = NDArray[np.float32]
F64 = NDArray[np.float64]


@dataclass(frozen=True)
class ClipInfo:
    """A clip's identity and annotation, as stored in the file header (``strike_joint``
    "" and ``contact_frame`` -1 for non-strikes; the last four for defences only, as
    ``clips.DefenceInfo``: files written before them load with None)."""

    name: str
    kind: str
    side: str | None
    strike_joint: str
    contact_frame: int
    defence: str | None = None
    zone: str | None = None
    block_joint: str | None = None
    cover_frame: int | None = None


@dataclass(frozen=True, eq=False)
class Database:
    """A built search database (see the module docstring for the shapes).

    Attributes:
        actor_height_m: height of the actor whose clips these are (size_a of eq. 1).
        clips: ``C`` clip annotations.
        clip_order: ``(C,)`` order code (-1: not a strike).
        clip_first: ``(C,)`` the clip's first start frame (row 0 of its hit table).
        clip_frames: ``(C,)`` frame count.
        clip_box_m: ``(C, 2, 3)`` low/high corners of the union of its poses' boxes.
        hit_path_m: ``(C, L, 3)`` strike point from the first start frame to the hit stop
            (``clips.HIT_TAIL_FRAMES`` after contact), capture coordinates, metres,
            padded with far points.
        pose_clip, pose_frame: ``(N,)`` which clip and frame each pose is.
        pose_root: ``(N, 3)`` root frame (yaw_rad, x_m, z_m) in the capture coordinates:
            the floor under the pelvis, +Z the clip's facing (``features``: built-in
            clips authored +Z, captures estimated), not the pelvis heading.
        pose_box_m: ``(N, 2, 3)`` box of the path from this frame on, in this root frame.
        poses: ``(N, P, 3)`` posture clouds from the adaptation representation drawn on
            the canonical unit-height body (``features``), in their root frames.
        weights: ``(P,)`` Kovar point weights (sum 1).
        centroids: ``(K, P, 3)`` cluster centroids (aligned clouds, normalised).
        group_ptr: ``(K * O + 1,)`` CSR offsets: leaves of cluster g, order o are
            ``group_leaves[group_ptr[g*O+o] : group_ptr[g*O+o+1]]``.
        group_leaves: ``(M,)`` pose indices (strike poses only).
        similar: ``(N, S)`` similar-pose links, -1 where unused.
    """

    actor_height_m: float
    clips: tuple[ClipInfo, ...]
    clip_order: I64
    clip_first: I64
    clip_frames: I64
    clip_box_m: F32
    hit_path_m: F32
    pose_clip: I32
    pose_frame: I32
    pose_root: F64
    pose_box_m: F32
    poses: F32
    weights: F64
    centroids: F32
    group_ptr: I64
    group_leaves: I32
    similar: I32

    def __post_init__(self) -> None:
        c, n, p = len(self.clips), self.pose_clip.shape[0], self.weights.shape[0]
        k = self.centroids.shape[0]
        expect = {
            "clip_order": (c,), "clip_first": (c,), "clip_frames": (c,), "clip_box_m": (c, 2, 3),
            "pose_frame": (n,), "pose_root": (n, 3), "pose_box_m": (n, 2, 3), "poses": (n, p, 3),
            "centroids": (k, p, 3), "group_ptr": (k * len(ORDERS) + 1,),
        }  # fmt: skip
        for name, shape in expect.items():
            if getattr(self, name).shape != shape:
                raise ValueError(f"{name} has shape {getattr(self, name).shape}, expected {shape}")
        if self.hit_path_m.shape[::2] != (c, 3) or self.similar.shape[0] != n:
            raise ValueError("hit_path_m or similar disagree with the clips and poses")
        if not self.actor_height_m > 0:
            raise ValueError(f"actor height must be positive, got {self.actor_height_m}")

    @property
    def n_poses(self) -> int:
        return int(self.pose_clip.shape[0])

    @property
    def n_clusters(self) -> int:
        return int(self.centroids.shape[0])

    @cached_property
    def pose_bank(self) -> bank.CloudBank:
        return bank.prepare(self.poses, self.weights)

    @cached_property
    def centroid_bank(self) -> bank.CloudBank:
        return bank.prepare(self.centroids, self.weights)

    @cached_property
    def index(self) -> SearchIndex:
        """The query layout (``sparring.server.search.index``), built on first use."""
        from sparring.server.search.index import build_index

        return build_index(self)

    @cached_property
    def pose_order(self) -> I64:
        return self.clip_order[self.pose_clip]

    @cached_property
    def order_poses(self) -> tuple[I64, ...]:
        """Per order, the indices of its poses (the exhaustive search's rows)."""
        return tuple(np.flatnonzero(self.pose_order == o) for o in range(len(ORDERS)))

    @cached_property
    def order_clips(self) -> tuple[I64, ...]:
        return tuple(np.flatnonzero(self.clip_order == o) for o in range(len(ORDERS)))

    def leaves(self, cluster: int, order: int) -> I32:
        g = cluster * len(ORDERS) + order
        return self.group_leaves[self.group_ptr[g] : self.group_ptr[g + 1]]

    def summary(self) -> dict[str, object]:
        kinds = [c.kind for c in self.clips]
        return {
            "clips": len(self.clips),
            "poses": self.n_poses,
            "clusters": self.n_clusters,
            "similar_per_leaf": int(self.similar.shape[1]),
            "actor_height_m": self.actor_height_m,
            "kinds": {k: kinds.count(k) for k in sorted(set(kinds))},
        }
