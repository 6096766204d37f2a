"""Smooth skin weights: how much each joint moves each vertex (linear blend skinning).

A vertex follows the joints of the solids it lies near, each weighted by the inverse of a
power of its distance to that solid's surface (plus a softening length, so a vertex on a
seam is shared evenly and one a few centimetres from it barely feels the far side). Only
the joint of the nearest solid, its parent and its children may take part: a thigh's
inner face is close to the other thigh, but must never follow it. The four largest
weights are kept and normalised, as glTF's ``JOINTS_0``/``WEIGHTS_0`` hold four.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from sparring.server.body.shapes import Array, Solid

INFLUENCES = 4
SOFTEN_M = 0.012  # the width of a seam between two solids' joints
POWER = 3.0


def neighbours(parents: NDArray[np.int64]) -> NDArray[np.bool_]:
    """``(J, J)``: which joints may share a vertex with which (itself, parent, children)."""
    n = parents.size
    near = np.eye(n, dtype=bool)
    child = np.arange(1, n)
    near[child, parents[1:]] = True
    near[parents[1:], child] = True
    return near


def skin_weights(
    solids: list[Solid], parents: NDArray[np.int64], distances_m: Array
) -> tuple[NDArray[np.uint16], NDArray[np.float32]]:
    """``(V, 4)`` joint indices and ``(V, 4)`` weights summing to 1 (unused slots: weight 0),
    from each vertex's distance to each solid, ``(V, S)`` metres."""
    d = np.maximum(distances_m, 0.0)
    owners = np.array([s.owner for s in solids])
    per_joint = np.zeros((d.shape[0], parents.size))
    np.add.at(per_joint.T, owners, ((SOFTEN_M + d) ** -POWER).T)
    nearest = owners[np.argmin(d, axis=1)]
    per_joint *= neighbours(parents)[nearest]
    top = np.argsort(-per_joint, axis=1)[:, :INFLUENCES]
    w = np.take_along_axis(per_joint, top, axis=1)
    w = w / w.sum(axis=1, keepdims=True)
    return _sorted(top, w)


def _sorted(top: NDArray[np.int64], w: Array) -> tuple[NDArray[np.uint16], NDArray[np.float32]]:
    """Weights in float32 that sum to 1 there too (the largest takes the rounding)."""
    w32 = w.astype(np.float32)
    w32[:, 0] += np.float32(1.0) - w32.sum(axis=1, dtype=np.float32)
    top = np.where(w32 > 0, top, 0)  # empty slots point at joint 0 with weight 0
    return top.astype(np.uint16), w32


def world_matrices(grot: Array, gpos_m: Array) -> Array:
    """``(..., J, 4, 4)`` joint matrices of a pose from its forward kinematics: ``grot``
    ``(..., J, 4)`` world rotations (x, y, z, w), ``gpos_m`` ``(..., J, 3)`` positions."""
    out = np.zeros((*gpos_m.shape[:-1], 4, 4))
    rot = Rotation.from_quat(np.reshape(grot, (-1, 4))).as_matrix()
    out[..., :3, :3] = rot.reshape(*gpos_m.shape[:-1], 3, 3)
    out[..., :3, 3] = gpos_m
    out[..., 3, 3] = 1.0
    return out


def skin(
    joints: NDArray[np.uint16],
    weights: NDArray[np.float32],
    vertices: Array,
    inverse_bind: Array,
    world: Array,
) -> Array:
    """``(..., V, 3)`` skinned vertices: sum of weight times world @ inverse_bind per joint.

    ``inverse_bind`` is ``(J, 4, 4)``, ``world`` ``(..., J, 4, 4)`` joint matrices of a pose.
    """
    m = world @ inverse_bind  # (..., J, 4, 4)
    blended = (m[..., joints, :, :] * weights[..., None, None]).sum(axis=-3)  # (..., V, 4, 4)
    return np.einsum("...ij,...j->...i", blended[..., :3, :3], vertices) + blended[..., :3, 3]
