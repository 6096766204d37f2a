"""Plausibility checks shared by the edges (plain floats: cheaper than numpy for 3-7 values).

The edges call these on every sample, so they avoid allocations; each edge turns a failed
check into its own ParseError.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

# Anything farther than this from the origin is a unit or parsing mistake, not a room.
MAX_ABS_M = 1e4
# A quaternion whose norm is within this of 1 is renormalised (float32 wire values, senders
# that print three decimals); farther off it is rejected rather than silently "fixed".
QUAT_NORM_TOL = 0.02


def position_problem(xyz: Sequence[float], max_abs: float = MAX_ABS_M) -> str | None:
    """None if all three coordinates are finite and within max_abs, else why not."""
    for v in xyz:
        if not math.isfinite(v):
            return "non-finite coordinate"
        if abs(v) > max_abs:
            return f"coordinate {v!r} beyond {max_abs:g}"
    return None


def unit_quaternion(xyzw: Sequence[float], tol: float = QUAT_NORM_TOL) -> tuple[float, ...] | None:
    """The quaternion normalised, or None if it is not finite or its norm is not within tol of 1."""
    if not all(math.isfinite(v) for v in xyzw):
        return None
    norm = math.sqrt(math.fsum(v * v for v in xyzw))
    if abs(norm - 1.0) > tol:
        return None
    return tuple(v / norm for v in xyzw)


def rotation_problem(columns: Sequence[float], tol: float = 1e-3) -> str | None:
    """None if nine values (a 3x3 matrix stored column by column, as DTrack sends it) form a
    rotation within tol (orthonormal columns, determinant +1), else why not.

    tol allows for trackers that print matrix entries with about six decimals.
    """
    a, b, c = columns[0:3], columns[3:6], columns[6:9]
    for u, v, want in ((a, a, 1), (b, b, 1), (c, c, 1), (a, b, 0), (a, c, 0), (b, c, 0)):
        if abs(u[0] * v[0] + u[1] * v[1] + u[2] * v[2] - want) > tol:
            return "columns are not orthonormal"
    cross = (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    if abs(cross[0] * c[0] + cross[1] * c[1] + cross[2] * c[2] - 1) > tol:
        return "determinant is not +1 (a mirror)"
    return None
