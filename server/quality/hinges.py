"""Knee and elbow flips: a hinge bending the other way, or swinging round, in one frame.

For a hinge root -> middle -> end (hip, knee, ankle), the bend normal is
``n = (middle - root) x (end - middle)``. A real knee bends about an axis fixed in the
thigh, so ``n`` expressed in the root joint's own frame keeps its direction. Between two
consecutive frames, both bent between ``BENT_RAD`` and ``FOLDED_RAD``, the hinge flips
when either
- that local normal turns by more than 90 degrees (it bends the other way, or the thigh
  twists round under a knee that stays put), or
- the middle joint's direction about the root -> end axis turns by more than
  ``SWING_RAD`` (the knee swinging round its limb line faster than any leg can).
Near full extension the normal is noise, so frames bent less than ``BENT_RAD`` never
count: a leg straightening and bending again the same way is no flip. Folded past
``FOLDED_RAD`` (beyond a human elbow's 145 degrees) the two segments are nearly
parallel again and the normal as ill-defined.

The first rule once compared the normal's side against the clip's mean normal instead. A
normal near perpendicular to that mean crossed it with 1-3 degrees of change: of the
search's first choices on issue 11's grid, 36 of accad's 44 "flips" (45 of Bandai's 54)
were such crossings with the limb turning under 55 degrees in the frame; 1 (5) of them
turned the local normal past 90 degrees. This rule counts 10 (14).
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


def _reversals(gpos_m: Array, grot: Array, hinges: Index) -> NDArray[np.bool_]:
    """``(F - 1, H)`` whether the bend normal, in the root joint's frame, turns by more
    than 90 degrees from each frame to the next."""
    u, w = _segments(gpos_m, hinges)
    local = _unit(quat.apply(quat.inv(grot[:, hinges[:, 0], :]), np.cross(u, w)))
    return np.asarray(np.sum(local[1:] * local[:-1], axis=-1) < 0.0)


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
    turned = _reversals(gpos_m, grot, hinges) | (swing_rad(gpos_m, hinges) > SWING_RAD)
    return np.asarray(both & turned)
