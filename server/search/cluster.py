"""Pose clustering (paper 3.2.2) and the leaves' ``similar`` links (figure 6).

k-means wants a Euclidean space; Kovar's distance is Euclidean after each cloud's
best yaw and floor shift. So the poses are first brought to a common alignment (a
generalised Procrustes pass: align every cloud onto the mean with the closed form,
re-average, repeat), then scikit-learn's k-means runs on the aligned, weight-scaled
clouds. The query compares its posture with the centroids by Kovar's distance itself.

``similar`` links point from each leaf to its nearest poses of other clips with the
same order that sit in the neighbouring clusters, so a search that probed one cluster
can still reach a better-timed pose across the cluster boundary.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from sparring.server.search import align, bank
from sparring.server.search.clips import ORDERS

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
Progress = Callable[[str, float], None]

#: Above this many poses k-means runs on mini-batches (exact Lloyd costs N*K per pass).
MINIBATCH_ABOVE = 20_000


def default_clusters(n_poses: int) -> int:
    """About sqrt(N) clusters: centroid scan and leaf scan then cost about the same."""
    return int(np.clip(round(np.sqrt(n_poses)), 2, 768))


def procrustes(poses: F64, weights: F64, rounds: int = 3) -> F64:
    """``(N, P, 3)`` clouds each moved by its best yaw/floor shift onto the common mean."""
    moved = np.asarray(poses, dtype=np.float64)
    for _ in range(rounds):
        mean = moved.mean(axis=0)
        a = bank.prepare(moved, weights).align(mean)
        moved = align.transform(moved, a.yaw_rad[:, None], a.x0[:, None], a.z0[:, None])
    return moved


def kmeans(flat: NDArray[np.float32], k: int, seed: int) -> tuple[NDArray[np.float32], I64]:
    """Centroids ``(k, D)`` and labels ``(N,)`` of weight-scaled flat clouds ``(N, D)``."""
    # Imported here: scikit-learn costs about 0.45 s, and only building a database needs it
    # (`sparring serve` checks its arguments before anything slow loads).
    from sklearn.cluster import KMeans, MiniBatchKMeans

    k = min(k, flat.shape[0])
    if flat.shape[0] > MINIBATCH_ABOVE:
        km: KMeans | MiniBatchKMeans = MiniBatchKMeans(
            k, random_state=seed, batch_size=8192, n_init=1, max_iter=30, reassignment_ratio=0.001
        )
    else:
        km = KMeans(k, random_state=seed, n_init=3)
    labels = km.fit_predict(flat)
    return km.cluster_centers_.astype(np.float32), labels.astype(np.int64)


def groups(labels: I64, pose_order: I64, k: int) -> tuple[I64, NDArray[np.int32]]:
    """CSR of the strike poses by (cluster, order): ``(K*O + 1,)`` offsets and leaves."""
    strike = np.flatnonzero(pose_order >= 0)
    key = labels[strike] * len(ORDERS) + pose_order[strike]
    order = np.argsort(key, kind="stable")
    counts = np.bincount(key, minlength=k * len(ORDERS))
    ptr = np.concatenate(([0], np.cumsum(counts))).astype(np.int64)
    return ptr, strike[order].astype(np.int32)


def _nearest_clusters(centres: NDArray[np.float32], n: int) -> I64:
    d = ((centres[:, None, :] - centres[None, :, :]) ** 2).sum(-1)
    np.fill_diagonal(d, np.inf)
    return np.argsort(d, axis=1)[:, : min(n, len(centres) - 1)]


def similar_links(
    flat: NDArray[np.float32], ptr: I64, leaves: NDArray[np.int32], pose_clip: NDArray[np.int32],
    centres: NDArray[np.float32], n_links: int, n_neighbours: int, progress: Progress | None = None,
) -> NDArray[np.int32]:  # fmt: skip
    """``(N, n_links)`` links from each leaf to near poses of other clips in nearby clusters."""
    links = np.full((flat.shape[0], n_links), -1, dtype=np.int32)
    near = _nearest_clusters(centres, n_neighbours)
    n_orders = len(ORDERS)
    for g in range(len(centres)):
        for o in range(n_orders):
            src = leaves[ptr[g * n_orders + o] : ptr[g * n_orders + o + 1]]
            dst = np.concatenate(
                [leaves[ptr[h * n_orders + o] : ptr[h * n_orders + o + 1]] for h in near[g]]
            )
            if len(src) and len(dst):
                links[src] = _closest(flat, src, dst, pose_clip, n_links)
        if progress is not None and g % 16 == 0:
            progress("links", (g + 1) / len(centres))
    return links


def _closest(
    flat: NDArray[np.float32], src: NDArray[np.int32], dst: NDArray[np.int32],
    pose_clip: NDArray[np.int32], n_links: int,
) -> NDArray[np.int32]:  # fmt: skip
    a, b = flat[src], flat[dst]
    d = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * (a @ b.T)
    d[pose_clip[src][:, None] == pose_clip[dst][None, :]] = np.inf
    m = min(n_links, len(dst))
    pick = (
        np.argpartition(d, m - 1, axis=1)[:, :m]
        if m < len(dst)
        else np.tile(np.arange(m), (len(src), 1))
    )
    out = np.full((len(src), n_links), -1, dtype=np.int32)
    chosen = np.take_along_axis(d, pick, axis=1)
    out[:, :m] = np.where(np.isfinite(chosen), dst[pick], -1)
    return out
