"""Knee and elbow flips: a hinge bending the other way, or swinging round, in one frame.

For a hinge root -> middle -> end (hip, knee, ankle), the bend normal is
``n = (middle - root) x (end - middle)``. A real knee bends about an axis fixed in the
thigh, so ``n`` expressed in the root joint's own frame keeps one direction; the
clip's reference is the sum of those local normals over all frames (bent frames
weigh most, near-straight ones almost nothing). Between two consecutive frames, both
bent between ``BENT_RAD`` and ``FOLDED_RAD``, the hinge flips when either
- the bend's sign against the reference reverses (it bends backwards), or
- the middle joint's direction about the root -> end axis turns by more than
  ``SWING_RAD`` (the knee swinging round its limb line faster than any leg can).
Near full extension the normal is noise, so frames bent less than ``BENT_RAD`` never
count: a leg straightening and bending again the same way is no flip. Folded past
``FOLDED_RAD`` (beyond a human elbow's 145 degrees) the two segments are nearly
parallel again and the normal as ill-defined.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import quat

Array = NDArray[np.float64]
Index = NDArray[np.int64]
BENT_RAD = np.deg2rad(15.0)
FOLDED_RAD = np.deg2rad(150.0)
SWING_RAD = np.deg2rad(90.0)


def _unit(v: Array) -> Array:
    return np.asarray(v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12))


def bend_rad(gpos_m: Array, hinges: Index) -> Array:
    """``(F, H)`` bend angle of each hinge (0 = straight), radians."""
    u, w = _segments(gpos_m, hinges)
    return np.asarray(np.arctan2(np.linalg.norm(np.cross(u, w), axis=-1), np.sum(u * w, axis=-1)))


def _segments(gpos_m: Array, hinges: Index) -> tuple[Array, Array]:
    p = gpos_m[:, hinges, :]  # (F, H, 3, 3)
    return p[..., 1, :] - p[..., 0, :], p[..., 2, :] - p[..., 1, :]


def _sign_flips(gpos_m: Array, grot: Array, hinges: Index) -> NDArray[np.bool_]:
    """``(F - 1, H)`` whether the bend's side reverses from each frame to the next."""
    u, w = _segments(gpos_m, hinges)
    local = quat.apply(quat.inv(grot[:, hinges[:, 0], :]), np.cross(u, w))
    side = np.sign(np.sum(local * local.sum(axis=0), axis=-1))
    return np.asarray(side[1:] != side[:-1])


def swing_rad(gpos_m: Array, hinges: Index) -> Array:
    """``(F - 1, H)`` how far the middle joint turns about the root -> end axis per frame."""
    p = gpos_m[:, hinges, :]
    axis = _unit(p[..., 2, :] - p[..., 0, :])
    m = p[..., 1, :] - p[..., 0, :]
    d = _unit(m - np.sum(m * axis, axis=-1, keepdims=True) * axis)
    cos = np.clip(np.sum(d[1:] * d[:-1], axis=-1), -1.0, 1.0)
    return np.asarray(np.arccos(cos))


def flips(gpos_m: Array, grot: Array, hinges: Index) -> NDArray[np.bool_]:
    """``(F - 1, H)`` flips (module docstring) of ``(H, 3)`` hinges, given FK output
    ``gpos_m`` ``(F, J, 3)`` and ``grot`` ``(F, J, 4)``."""
    bend = bend_rad(gpos_m, hinges)
    bent = (bend >= BENT_RAD) & (bend <= FOLDED_RAD)
    both = bent[1:] & bent[:-1]
    turned = _sign_flips(gpos_m, grot, hinges) | (swing_rad(gpos_m, hinges) > SWING_RAD)
    return np.asarray(both & turned)
