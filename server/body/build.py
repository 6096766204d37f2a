"""A character's skinned body: surface, colours and skin weights on its rest skeleton.

``build(character)`` samples the body's solids (``figure``) on a grid about a centimetre
apart (scaled with the character's height, so every body has about the same vertex count),
extracts one closed surface (``mesher``), dresses it (``style``) and binds it to the bones
(``weights``). The bind pose is the skeleton's rest pose with every rotation at identity,
exactly what the stream's skeleton describes, so a client applies each frame's local
rotations to these bones as they come.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial

import numpy as np
from numpy.typing import NDArray

from sparring.server.body import figure, mesher, shapes, style, weights
from sparring.server.body.shapes import Array, Solid
from sparring.server.motion import kinematics
from sparring.server.motion.characters import Character
from sparring.server.motion.skeleton import Skeleton

STEP_M = 0.012  # grid spacing for a 1.75 m body
# Level of detail -> grid spacing (1.75 m body): 0 has ~15 000 vertices, 1 ~7 000, for
# renderers that skin on the CPU (a software rasteriser drew 0 at 0.74 of the capsule
# mannequin's frame rate, 1 at 1.04).
LOD_STEPS_M = (STEP_M, 0.018)
STRIKE_RADIUS_M = 0.025  # a strike point's vertices: those this close to it at rest


@dataclass(frozen=True, eq=False)
class Body:
    """A skinned body, ready for glTF.

    Attributes:
        name: the character's name.
        skeleton: the rest skeleton the body is bound to (J joints).
        positions_m: ``(V, 3)`` rest-pose vertices, world metres.
        normals: ``(V, 3)`` unit outward normals.
        colours: ``(V, 3)`` linear RGB in 0..1.
        triangles: ``(T, 3)`` vertex indices, counter-clockwise seen from outside.
        joints: ``(V, 4)`` joint indices; ``weights``: ``(V, 4)`` float32, each row sums to 1.
        inverse_bind: ``(J, 4, 4)`` the inverse of each joint's rest world matrix.
        strike_vertices: strike joint name -> indices of the vertices at that strike point.
        look: the gi and belt colours (sRGB hex).
    """

    name: str
    skeleton: Skeleton
    positions_m: Array
    normals: Array
    colours: Array
    triangles: NDArray[np.int64]
    joints: NDArray[np.uint16]
    weights: NDArray[np.float32]
    inverse_bind: Array
    strike_vertices: dict[str, NDArray[np.int64]] = field(default_factory=dict)
    look: style.Look = style.LOOKS["master"]

    def __post_init__(self) -> None:
        v, j = len(self.positions_m), self.skeleton.n_joints
        for name, shape in (
            ("positions_m", (v, 3)),
            ("normals", (v, 3)),
            ("colours", (v, 3)),
            ("joints", (v, 4)),
            ("weights", (v, 4)),
            ("inverse_bind", (j, 4, 4)),
        ):
            if getattr(self, name).shape != shape:
                raise ValueError(f"{name} is {getattr(self, name).shape}, expected {shape}")
        if self.triangles.ndim != 2 or self.triangles.shape[1] != 3:
            raise ValueError(f"triangles must be (T, 3), got {self.triangles.shape}")
        if self.triangles.size and not 0 <= self.triangles.min() <= self.triangles.max() < v:
            raise ValueError("a triangle names a vertex that does not exist")
        if self.joints.size and self.joints.max() >= j:
            raise ValueError("a vertex names a joint that does not exist")


def inverse_bind(skeleton: Skeleton) -> Array:
    """``(J, 4, 4)``: rest rotations are identity, so each is a translation by -position."""
    out = np.tile(np.eye(4), (skeleton.n_joints, 1, 1))
    out[:, :3, 3] = -kinematics.rest_positions(skeleton)
    return out


def build(character: Character, step_m: float | None = None, lod: int = 0) -> Body:
    """The character's skinned body (about 1 s and 15 000 vertices at the default step);
    ``lod``: the level of detail's step (``LOD_STEPS_M``) unless ``step_m`` is given."""
    solids = figure.solids(character)
    scale = character.height_m / figure.REFERENCE_HEIGHT_M
    step = step_m if step_m is not None else LOD_STEPS_M[lod] * scale
    body_field = partial(shapes.body_field, solids)
    vertices, triangles = mesher.surface_nets(*_sample(solids, step), step)
    vertices, normals = mesher.project(body_field, vertices)
    skeleton = character.skeleton
    to_solids = shapes.distances(solids, vertices)
    joints, w = weights.skin_weights(solids, skeleton.parents, to_solids)
    nearest = np.argmin(to_solids, axis=1)
    kit = style.look(character.name)
    return Body(
        character.name, skeleton, vertices, normals,
        style.paint(solids, vertices, nearest, _belt(character), kit), triangles, joints, w,
        inverse_bind(skeleton), _strike_vertices(character, vertices), kit,
    )  # fmt: skip


def _sample(solids: list[Solid], step: float) -> tuple[Array, Array]:
    """The field on a grid holding every solid with two empty cells around it."""
    lo = np.min([s.bounds()[0] for s in solids], axis=0) - 2.5 * step
    hi = np.max([s.bounds()[1] for s in solids], axis=0) + 2.5 * step
    n = np.ceil((hi - lo) / step).astype(int) + 1
    values = np.full(tuple(n), np.inf)
    axes = [lo[i] + step * np.arange(n[i]) for i in range(3)]
    for s in solids:  # each solid only where it can reach: a fraction of the grid
        a, b = s.bounds()
        i0 = np.maximum(np.floor((a - s.blend_m - lo) / step).astype(int) - 1, 0)
        i1 = np.minimum(np.ceil((b + s.blend_m - lo) / step).astype(int) + 2, n)
        block = tuple(slice(i0[k], i1[k]) for k in range(3))
        grid = np.stack(np.meshgrid(*(axes[k][block[k]] for k in range(3)), indexing="ij"), -1)
        values[block] = shapes.smooth_min(values[block], s.distance(grid), s.blend_m)
    return np.minimum(values, 1.0), lo


def _belt(character: Character) -> tuple[float, float]:
    """The belt's band (m above the floor): a hand's width, just above the hips joint."""
    hips = float(character.skeleton.offsets_m[0, 1])
    w = 0.028 * character.height_m / figure.REFERENCE_HEIGHT_M
    return hips + 0.06 - w, hips + 0.06 + w


def _strike_vertices(character: Character, vertices: Array) -> dict[str, NDArray[np.int64]]:
    rest = kinematics.rest_positions(character.skeleton)
    out = {}
    for joint in character.strike_joints.values():
        d = np.linalg.norm(vertices - rest[character.skeleton.names.index(joint)], axis=1)
        out[joint] = np.flatnonzero(d < max(STRIKE_RADIUS_M, float(d.min()) + 0.005))
    return out
