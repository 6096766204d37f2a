"""A closed triangle mesh of the zero set of a signed distance field (naive surface nets).

The field is sampled on a regular grid. Every cell the surface crosses gets one vertex, the
mean of the points where the surface cuts the cell's edges; every grid edge the surface
crosses joins the four cells around it into a quad, split along its shorter diagonal and
turned so it faces out of the solid. One vertex per crossed cell keeps the mesh closed and
the vertices evenly spread (unlike marching cubes' slivers), and needs no case tables.
The vertices are then pulled onto the true surface along the field's gradient.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Field = Callable[[Array], Array]

# For an edge along axis a, the four cells around it: offsets along the two other axes,
# in a cycle that, with (a, a+1, a+2) right-handed, faces +a.
_AROUND = ((0, 0), (-1, 0), (-1, -1), (0, -1))


def surface_nets(values: Array, origin: Array, step_m: float) -> tuple[Array, NDArray[np.int64]]:
    """Vertices ``(V, 3)`` (metres) and triangles ``(T, 3)`` of ``values < 0``'s boundary.

    ``values`` is ``(nx, ny, nz)``, the field at ``origin + step_m * (i, j, k)``; it must be
    positive all along the grid's faces (the solid inside the grid).
    """
    if min(values.shape) < 3 or values.ndim != 3:
        raise ValueError(f"need a (nx, ny, nz) grid of at least 3 each, got {values.shape}")
    inside = values < 0
    if inside[[0, -1]].any() or inside[:, [0, -1]].any() or inside[:, :, [0, -1]].any():
        raise ValueError("the solid touches the grid's faces: widen the grid")
    cells = np.array(values.shape) - 1
    sums = np.zeros((int(np.prod(cells)), 3))
    counts = np.zeros(int(np.prod(cells)))
    quads = []
    for axis in range(3):
        lo, crossing = _crossings(values, inside, axis)
        point = (lo + crossing[:, None] * _unit(axis)) * step_m + origin
        for du, dv in _AROUND:
            cell = _neighbour(lo, axis, du, dv)
            flat = np.ravel_multi_index(cell.T, cells)
            np.add.at(sums, flat, point)
            np.add.at(counts, flat, 1.0)
        quads.append(_quads(lo, axis, inside[tuple(lo.T)], cells))
    used = np.flatnonzero(counts)
    remap = np.full(counts.shape, -1)
    remap[used] = np.arange(used.size)
    vertices = sums[used] / counts[used, None]
    faces = remap[np.concatenate(quads)]
    return vertices, _split(vertices, faces)


def _unit(axis: int) -> NDArray[np.int64]:
    e = np.zeros(3, dtype=np.int64)
    e[axis] = 1
    return e


def _crossings(
    values: Array, inside: NDArray[np.bool_], axis: int
) -> tuple[NDArray[np.int64], Array]:
    """Grid edges along ``axis`` the surface crosses: their lower ends, and where (0..1)."""
    n = values.shape[axis] - 1
    a = np.take(inside, range(n), axis=axis)
    b = np.take(inside, range(1, n + 1), axis=axis)
    lo = np.argwhere(a != b)
    hi = lo + _unit(axis)
    f0, f1 = values[tuple(lo.T)], values[tuple(hi.T)]
    return lo, f0 / (f0 - f1)


def _neighbour(lo: NDArray[np.int64], axis: int, du: int, dv: int) -> NDArray[np.int64]:
    cell = lo.copy()
    cell[:, (axis + 1) % 3] += du
    cell[:, (axis + 2) % 3] += dv
    return cell


def _quads(
    lo: NDArray[np.int64], axis: int, low_inside: NDArray[np.bool_], cells: NDArray[np.int64]
) -> NDArray[np.int64]:
    """``(Q, 4)`` flat cell indices per crossed edge, facing out of the solid."""
    ring = np.stack(
        [np.ravel_multi_index(_neighbour(lo, axis, du, dv).T, cells) for du, dv in _AROUND],
        axis=1,
    )
    ring[~low_inside] = ring[~low_inside][:, ::-1]  # the solid beyond the edge: face -axis
    return ring


def _split(vertices: Array, quads: NDArray[np.int64]) -> NDArray[np.int64]:
    """Two triangles per quad, cut along the shorter diagonal."""
    p = vertices[quads]
    short02 = np.linalg.norm(p[:, 0] - p[:, 2], axis=1) <= np.linalg.norm(p[:, 1] - p[:, 3], axis=1)
    a = np.where(short02[:, None], quads[:, [0, 1, 2]], quads[:, [0, 1, 3]])
    b = np.where(short02[:, None], quads[:, [0, 2, 3]], quads[:, [1, 2, 3]])
    return np.concatenate([a, b])


def gradient(f: Field, p: Array, h_m: float = 1e-4) -> Array:
    """``(..., 3)`` central-difference gradient of a field at points ``p``."""
    e = np.eye(3) * h_m
    return np.stack([(f(p + e[i]) - f(p - e[i])) / (2 * h_m) for i in range(3)], axis=-1)


def project(f: Field, p: Array) -> tuple[Array, Array]:
    """Points moved onto the field's zero set by a Newton step along its gradient, and the
    unit outward normals there (surface nets' vertices are within a cell of the surface,
    where one step lands within a fraction of a millimetre)."""
    g = gradient(f, p)
    g2 = np.maximum((g * g).sum(axis=-1), 1e-12)
    on = p - (f(p) / g2)[:, None] * g
    return on, g / np.sqrt(g2)[:, None]
