"""Many posture clouds prepared so that aligning one query onto all of them is one matmul.

Kovar's closed form (``align.py``) needs, per stored cloud, only its weighted centroid,
its centred coordinates and its weighted spread. Precomputing those turns the three
weighted sums of the query (``A``, ``B`` and the vertical cross term) into a single
``(N, 3P) @ (3P, 3)`` product, so a query against a million poses costs one BLAS call
plus a few element-wise passes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.search.align import Alignment

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class CloudBank:
    """``N`` clouds of ``P`` points, prepared for alignment of a query onto each.

    Attributes:
        centred: ``(N, 3P)`` float32: centred x of the P points, centred z, then y.
        centroid: ``(N, 2)`` weighted mean (x, z) of each cloud.
        spread: ``(N,)`` ``sum w (x~^2 + z~^2 + y^2)``.
        weights: ``(P,)`` point weights, summing to 1.
    """

    centred: F32
    centroid: F64
    spread: F64
    weights: F64

    def __post_init__(self) -> None:
        n, p = self.centroid.shape[0], self.weights.shape[0]
        if self.centred.shape != (n, 3 * p) or self.spread.shape != (n,):
            raise ValueError(
                f"bank arrays disagree: {self.centred.shape}, {self.spread.shape}, P={p}"
            )

    @property
    def n_clouds(self) -> int:
        return int(self.centroid.shape[0])

    def align(
        self, query: NDArray[np.floating], rows: NDArray[np.intp] | slice | None = None
    ) -> Alignment:
        return self.align_parts(query, rows)[0]

    def align_parts(
        self, query: NDArray[np.floating], rows: NDArray[np.intp] | slice | None = None
    ) -> tuple[Alignment, F64, float]:
        """Align every stored cloud (or ``rows`` of them: indices, or a slice, which
        reads the contiguous clouds without copying them) onto ``query`` ``(P, 3)``.

        The cost is the weighted mean squared distance (weights sum to 1).
        ``align_parts`` also gives ``|A + iB|`` per cloud ``(n,)`` and the query's
        horizontal spread ``sum w |u|^2``: the cluster walk bounds the turn with them.
        """
        q = np.asarray(query, dtype=np.float64)
        w = self.weights
        qbar = w @ q[:, [0, 2]]
        ux, uz, y = q[:, 0] - qbar[0], q[:, 2] - qbar[1], q[:, 1]
        zero = np.zeros_like(y)
        m = np.stack(
            (
                np.concatenate((w * ux, w * uz, zero)),
                np.concatenate((-w * uz, w * ux, zero)),
                np.concatenate((zero, zero, w * y)),
            ),
            axis=1,
        ).astype(np.float32)
        sel = self.centred if rows is None else self.centred[rows]
        abc = (sel @ m).astype(np.float64)
        spread = self.spread if rows is None else self.spread[rows]
        pbar = self.centroid if rows is None else self.centroid[rows]
        horizontal = float(w @ (ux**2 + uz**2))
        al, h = _finish(abc, spread + horizontal + float(w @ y**2), qbar, pbar)
        return al, h, horizontal


def _finish(abc: F64, spreads: F64, qbar: F64, pbar: F64) -> tuple[Alignment, F64]:
    a, b, cross_y = abc[:, 0], abc[:, 1], abc[:, 2]
    theta = np.arctan2(b, a)
    c, s = np.cos(theta), np.sin(theta)
    x0 = qbar[0] - (pbar[:, 0] * c + pbar[:, 1] * s)
    z0 = qbar[1] - (-pbar[:, 0] * s + pbar[:, 1] * c)
    h = np.hypot(a, b)
    cost = np.maximum(spreads - 2.0 * cross_y - 2.0 * h, 0.0)
    return Alignment(theta, x0, z0, cost), h


def normalised_weights(weights: NDArray[np.floating]) -> F64:
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim != 1 or np.any(w < 0) or not w.sum() > 0:
        raise ValueError("point weights must be a non-negative (P,) vector, not all zero")
    return w / w.sum()


def prepare(clouds: NDArray[np.floating], weights: NDArray[np.floating]) -> CloudBank:
    """A bank from clouds ``(N, P, 3)`` and point weights ``(P,)``."""
    pts = np.asarray(clouds, dtype=np.float64)
    w = normalised_weights(weights)
    centroid = np.einsum("npk,p->nk", pts[:, :, [0, 2]], w)
    cx = pts[:, :, 0] - centroid[:, :1]
    cz = pts[:, :, 2] - centroid[:, 1:]
    y = pts[:, :, 1]
    spread = (cx**2 + cz**2 + y**2) @ w
    centred = np.concatenate((cx, cz, y), axis=1).astype(np.float32)
    return CloudBank(centred, centroid, spread, w)
