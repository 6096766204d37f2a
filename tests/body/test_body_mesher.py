"""Surface nets on fields whose surfaces are known: spheres."""

from __future__ import annotations

import numpy as np
import pytest

from sparring.server.body import mesher


def _grid(centres: list[tuple[float, float, float]], radius: float, step: float) -> np.ndarray:
    axis = np.arange(-1.0, 1.0 + step / 2, step)
    p = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1)
    d = [np.linalg.norm(p - np.array(c), axis=-1) - radius for c in centres]
    return np.min(d, axis=0)


def euler(vertices: np.ndarray, triangles: np.ndarray) -> tuple[int, np.ndarray]:
    """V - E + F, and how many triangles share each edge."""
    edges = np.sort(
        np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]]), axis=1
    )
    unique, counts = np.unique(edges, axis=0, return_counts=True)
    return len(vertices) - len(unique) + len(triangles), counts


def signed_volume(vertices: np.ndarray, triangles: np.ndarray) -> float:
    a, b, c = (vertices[triangles[:, i]] for i in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6)


def test_a_sphere_is_one_closed_outward_surface_on_the_sphere() -> None:
    step = 0.05
    v, t = mesher.surface_nets(_grid([(0.1, 0.0, -0.05)], 0.6, step), np.full(3, -1.0), step)
    chi, shared = euler(v, t)
    assert chi == 2 and np.all(shared == 2)  # closed, no handles: a sphere's topology
    r = np.linalg.norm(v - [0.1, 0.0, -0.05], axis=1)
    assert np.abs(r - 0.6).max() < 0.4 * step  # before projection: within the cell
    assert signed_volume(v, t) == pytest.approx(4 / 3 * np.pi * 0.6**3, rel=0.03)  # > 0: faces out


def test_projection_puts_vertices_on_the_surface_and_normals_point_out() -> None:
    step = 0.1

    def field(p: np.ndarray) -> np.ndarray:
        return np.linalg.norm(p, axis=-1) - 0.5

    v, _ = mesher.surface_nets(_grid([(0.0, 0.0, 0.0)], 0.5, step), np.full(3, -1.0), step)
    on, n = mesher.project(field, v)
    assert np.abs(np.linalg.norm(on, axis=1) - 0.5).max() < 1e-6
    np.testing.assert_allclose(n, on / 0.5, atol=1e-6)


def test_two_apart_spheres_give_two_surfaces() -> None:
    step = 0.05
    v, t = mesher.surface_nets(
        _grid([(-0.5, 0, 0), (0.5, 0, 0)], 0.3, step), np.full(3, -1.0), step
    )
    assert euler(v, t)[0] == 4


def test_a_solid_touching_the_grid_is_refused() -> None:
    with pytest.raises(ValueError, match="touches the grid"):
        mesher.surface_nets(_grid([(0.9, 0, 0)], 0.3, 0.05), np.full(3, -1.0), 0.05)
