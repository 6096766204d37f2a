"""Which defence meets an incoming strike, and how it is fitted to it.

The candidates are the defence clips (library type "defence": blocks by arm and zone,
slips, the duck), each described on the fighter's character by ``Cover``: where the
clip has the blocking forearm's middle and the head's centre at its cover frame (the
frame it is in place), in the root frame it starts from (floor under the pelvis, +Z
facing). Against a strike's straight path (in that frame):

- a block of the zone the strike aims at (head: a high block, trunk: a low one) is
  fitted by moving its fist by the offset that puts the forearm's middle on the nearest
  point of the path; it qualifies if that offset is at most ``MAX_FIT_M``;
- an evasion (a slip or the duck, head strikes only) is not fitted; it qualifies if the
  path then misses the head by ``CLEAR_M`` or more (beyond the head's and the fist's
  radii).

A candidate costs its cover time (a strike is fast: the sooner in place the better) plus
its fit at ``FIT_COST_S_M`` (a small fit keeps the clip's own arm), evasions
``EVADE_COST_S`` more (a block leaves the fighter in place to answer). The cheapest
qualifying candidate wins; None when nothing qualifies. Pure: arrays in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

MAX_FIT_M = 0.15
CLEAR_M = 0.05
FIT_COST_S_M = 0.2
EVADE_COST_S = 0.02
ZONE_OF_TARGET = {"head": "head", "trunk": "trunk"}


@dataclass(frozen=True, eq=False)
class Cover:
    """One defence clip on one character, at its cover frame, in its start's root frame.

    forearm_m: ``(3,)`` the blocking forearm's middle (blocks), else None.
    head_m: ``(3,)`` the head's centre. cover_s: from the clip's start to the cover frame.
    """

    clip: str
    defence: str  # block | slip | duck
    zone: str  # head | trunk
    fist: str | None  # a block's fist joint
    forearm_m: NDArray[np.float64] | None
    head_m: NDArray[np.float64]
    cover_s: float


@dataclass(frozen=True, eq=False)
class Fit:
    """The chosen defence: ``offset_m`` ``(3,)`` moves a block's fist (root frame, metres);
    ``margin_m``: how far the path then passes from the forearm's middle (blocks) or beyond
    the head (evasions)."""

    cover: Cover
    offset_m: NDArray[np.float64]
    cost: float
    margin_m: float


def nearest_on_path(
    p0: NDArray[np.float64], v: NDArray[np.float64], point: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``(3,)`` the point of the line through ``p0`` along ``v`` nearest to ``point``."""
    vv = max(float(v @ v), 1e-12)
    return p0 + float((point - p0) @ v) / vv * v


def _fit(c: Cover, p0: NDArray[np.float64], v: NDArray[np.float64], gap_m: float) -> Fit | None:
    if c.defence == "block":
        assert c.forearm_m is not None
        offset = nearest_on_path(p0, v, c.forearm_m) - c.forearm_m
        size = float(np.linalg.norm(offset))
        cost = c.cover_s + FIT_COST_S_M * size
        return Fit(c, offset, cost, 0.0) if size <= MAX_FIT_M else None
    clear = float(np.linalg.norm(nearest_on_path(p0, v, c.head_m) - c.head_m)) - gap_m
    cost = c.cover_s + EVADE_COST_S
    return Fit(c, np.zeros(3), cost, clear) if clear >= CLEAR_M else None


def choose(
    covers: list[Cover],
    target: str,
    pos_m: NDArray[np.float64],
    vel_m_s: NDArray[np.float64],
    gap_m: float,
) -> Fit | None:
    """The best defence against a strike at ``pos_m`` moving along ``vel_m_s`` (``(3,)``
    each, root frame) aimed at ``target`` ("head" or "trunk"). ``gap_m``: the head's
    radius plus the fist's, on this character."""
    zone = ZONE_OF_TARGET.get(target)
    fits = [
        f
        for c in covers
        if c.zone == zone and (c.defence == "block" or zone == "head")
        for f in [_fit(c, pos_m, vel_m_s, gap_m)]
        if f is not None
    ]
    return min(fits, key=lambda f: f.cost) if fits else None
