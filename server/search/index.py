"""The database laid out for the query: figure 6's groups as contiguous slices.

``Database`` keeps the file's layout (poses in clip order, leaves as a CSR over
(cluster, order)). The query wants the opposite: every (order, cluster) group one
contiguous run of rows, so that a group, or a whole order for the exhaustive
reference, is a slice rather than a gather. ``SearchIndex`` is that permutation of
the strike poses, plus what the clustered walk bounds each group with:

- its **radius**: the largest Kovar distance from the cluster's centroid to one of
  the group's poses. Kovar's distance is a metric on postures modulo a turn about +Y
  and a floor shift (the quotient of a Euclidean distance by isometries), so for any
  posture q and pose p of the group ``d_q(q, p) >= d_q(q, centroid) - radius``;
- its **box**: the union of its poses' remaining-path boxes, so a target outside it
  is outside every pose's box (the box rule drops the whole group at once);
- its **common box**: the same paths moved by each pose's own alignment onto the
  centroid (the cluster's common frame), unioned. A query aligned onto the centroid
  then bounds every pose's d_c at once (``query``: each pose's alignment onto the
  query differs from the centroid's by a turn about the shared centroid that the
  radius bounds).

Built once per database (about a second at 250k poses), never per query.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.search import align, bank, build, features, threads
from sparring.server.search.clips import ORDERS
from sparring.server.search.database import Database

I64 = NDArray[np.int64]
F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
_CHUNK = 65536


@dataclass(frozen=True, eq=False)
class SearchIndex:
    """Strike poses in (order, cluster) order; G = O * K groups, group ``o * K + k``.

    Attributes:
        pose: ``(M,)`` database pose index of each row.
        bank: the rows' posture clouds, prepared for alignment.
        box: ``(M, 2, 3)`` each row's remaining-path box (``Database.pose_box_m``).
        clip, offset: ``(M,)`` the row's clip and its start frame's row in the hit table.
        root: ``(M, 3)`` the row's root frame (yaw_rad, x_m, z_m).
        group_ptr: ``(G + 1,)`` rows of group g are ``group_ptr[g] : group_ptr[g + 1]``.
        group_radius: ``(G,)`` Kovar radius about the centroid, unit of the clouds.
        group_box: ``(G, 2, 3)`` union of the group's boxes (empty groups: inverted).
        row_of_pose: ``(N,)`` row of each database pose, -1 for none.
        common_box: ``(G, 2, 3)`` union of the group's remaining paths in its cluster's
            common frame, metres at the actor's scale (empty groups: inverted).
        box6: ``(M, 6)`` float32 ``(lo, -hi)`` of ``box``: the box rule is then one
            comparison with ``(c, -c)``.
        path_planes: ``(C, 3, L)`` float32 ``Database.hit_path_m`` with x, y, z as
            contiguous planes (the distance to a target is three plane operations).
    """

    pose: I64
    bank: bank.CloudBank
    box: F32
    clip: I64
    offset: I64
    root: F64
    group_ptr: I64
    group_radius: F64
    group_box: F32
    row_of_pose: I64
    common_box: F32
    box6: F32
    path_planes: F32

    @property
    def n_clusters(self) -> int:
        return (len(self.group_ptr) - 1) // len(ORDERS)

    def order_rows(self, order: int) -> slice:
        k = self.n_clusters
        return slice(int(self.group_ptr[order * k]), int(self.group_ptr[(order + 1) * k]))


def _common_boxes(db: Database, pose: I64, al: align.Alignment) -> F64:
    """``(n, 2, 3)`` each pose's remaining hit path, moved by ``al`` into its common frame."""
    clip = db.pose_clip[pose]
    path = db.hit_path_m[clip].astype(np.float64)
    h = db.actor_height_m
    local = features.in_root_frame(path, db.pose_root[pose])
    moved = align.transform(local, al.yaw_rad[:, None], al.x0[:, None] * h, al.z0[:, None] * h)
    k = np.arange(path.shape[1])[None, :]
    keep = (k >= (db.pose_frame[pose] - db.clip_first[clip])[:, None]) & (
        path[..., 0] < build.FAR_M / 2
    )
    lo = np.where(keep[..., None], moved, np.inf).min(axis=1)
    hi = np.where(keep[..., None], moved, -np.inf).max(axis=1)
    return np.stack((lo, hi), axis=1)


def _to_centroids(db: Database, pose: I64, cluster: I64) -> tuple[F64, F64]:
    """Kovar distance of each pose to its own cluster's centroid, and its common-frame
    path box (chunked: big temporaries)."""
    dist, boxes = np.empty(len(pose)), np.empty((len(pose), 2, 3))
    for a in range(0, len(pose), _CHUNK):
        p, c = pose[a : a + _CHUNK], cluster[a : a + _CHUNK]
        al = align.align(db.centroids[c].astype(np.float64), db.poses[p].astype(np.float64),
                         db.weights)  # fmt: skip
        dist[a : a + _CHUNK] = np.sqrt(al.cost)
        boxes[a : a + _CHUNK] = _common_boxes(db, p, al)
    return dist, boxes


def _per_group(values: NDArray[np.generic], ptr: I64, fill: float, fn: np.ufunc) -> NDArray:
    """``fn.reduceat`` over the groups of ``ptr``, ``fill`` for empty groups."""
    out = np.full((len(ptr) - 1, *values.shape[1:]), fill, dtype=values.dtype)
    full = np.flatnonzero(np.diff(ptr) > 0)
    if len(full):
        out[full] = fn.reduceat(values, ptr[full], axis=0)
    return out


def _union(boxes: NDArray[np.floating], ptr: I64) -> F32:
    lo = _per_group(boxes[:, 0], ptr, np.inf, np.minimum)
    hi = _per_group(boxes[:, 1], ptr, -np.inf, np.maximum)
    return np.stack((lo, hi), axis=1).astype(np.float32)


def build_index(db: Database) -> SearchIndex:
    """The query layout of ``db`` (see the module docstring)."""
    n_o, k = len(ORDERS), db.n_clusters
    ptr = db.group_ptr
    counts = np.diff(ptr)
    cluster = np.repeat(np.arange(k * n_o) // n_o, counts)
    order = np.repeat(np.arange(k * n_o) % n_o, counts)
    perm = np.lexsort((cluster, order))  # stable: leaves keep their order within a group
    pose = db.group_leaves.astype(np.int64)[perm]
    cluster = cluster[perm]
    key = order[perm] * k + cluster
    gptr = np.concatenate(([0], np.cumsum(np.bincount(key, minlength=n_o * k)))).astype(np.int64)
    dist, common = _to_centroids(db, pose, cluster)
    radius = _per_group(dist, gptr, 0.0, np.maximum)
    box = db.pose_box_m[pose]
    clip = db.pose_clip[pose].astype(np.int64)
    threads.warm()  # the first query should not pay the BLAS library scan
    row_of_pose = np.full(db.n_poses, -1, dtype=np.int64)
    row_of_pose[pose] = np.arange(len(pose))
    return SearchIndex(
        pose=pose, bank=bank.prepare(db.poses[pose], db.weights), box=box, clip=clip,
        offset=(db.pose_frame[pose] - db.clip_first[clip]).astype(np.int64),
        root=db.pose_root[pose], group_ptr=gptr, group_radius=radius,
        group_box=_union(box, gptr), row_of_pose=row_of_pose, common_box=_union(common, gptr),
        box6=np.concatenate((box[:, 0], -box[:, 1]), axis=1).astype(np.float32),
        path_planes=np.ascontiguousarray(db.hit_path_m.transpose(0, 2, 1)),
    )  # fmt: skip
