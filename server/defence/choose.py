"""Which defence meets an incoming strike, and how it is fitted to it.

The candidates are the defence clips (library type "defence": blocks by arm and zone,
slips, the duck), each described on the fighter's character by ``Cover``: where the
clip has the blocking forearm's middle and the head's centre at its cover frame (the
frame it is in place), in the root frame it starts from (floor under the pelvis, +Z
facing). Against a strike's straight path (in that frame):

- a block of the zone the strike aims at (head: a high or side block, trunk: a low one)
  is fitted by moving its fist by the offset that puts the forearm's middle on the path:
  on its point nearest the forearm, but no nearer the target than ``intercept_m`` (the
  target's radius and the forearm's: a forearm on the face stops nothing); it qualifies
  if that offset is at most ``MAX_FIT_M``;
- an evasion (a slip or the duck, head strikes only) is not fitted; it qualifies if the
  path then misses the head and the trunk by ``CLEAR_M`` or more (beyond their radii and
  the fist's: a slip that takes the head off a punch's line can leave the shoulder on it).

A candidate costs its cover time (a strike is fast: the sooner in place the better) plus
its fit at ``FIT_COST_S_M`` (a small fit keeps the clip's own arm), evasions
``EVADE_COST_S`` more (a block leaves the fighter in place to answer). The cheapest
qualifying candidate wins; None when nothing qualifies. Pure: arrays in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.defence import hits

MAX_FIT_M = 0.2  # 15 cm left the kid, punched at from above, with no block that fits
INTERCEPT_M = 0.16  # from the target's centre: the head's radius and a forearm's
CLEAR_M = 0.05
FIT_COST_S_M = 0.2
#: A captured duck clear at its cover (0.067 s) let a fist by within 5 cm on its way
#: down; at 0.02 it beat the high blocks that fit. The built-in evasions (0.133 s) lose to
#: any block that fits at either value.
EVADE_COST_S = 0.04
ZONE_OF_TARGET = {"head": "head", "trunk": "trunk"}
TRUNK_SAMPLES = 9  # points along each trunk capsule (12 cm apart at most on a 2 m giant)


@dataclass(frozen=True, eq=False)
class Cover:
    """One defence clip on one character, at its cover frame, in its start's root frame.

    forearm_m: ``(3,)`` the blocking forearm's middle (blocks), else None.
    head_m: ``(3,)`` the head's centre. cover_s: from the clip's start to the cover frame.
    trunk_m: ``(C, 2, 3)`` the trunk's capsules (ends) and trunk_radius_m ``(C,)`` their
    radii, metres (None: only the head is checked).
    """

    clip: str
    defence: str  # block | slip | duck
    zone: str  # head | trunk
    fist: str | None  # a block's fist joint
    forearm_m: NDArray[np.float64] | None
    head_m: NDArray[np.float64]
    cover_s: float
    trunk_m: NDArray[np.float64] | None = None
    trunk_radius_m: NDArray[np.float64] | None = None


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


def intercept_m(target: str, height_m: float) -> float:
    """How far from ``target``'s centre (its axis, for the trunk) a forearm must meet the
    fist: the target's radius and the forearm's, on a character ``height_m`` tall. On a
    wide trunk a forearm at the head's 0.16 m was behind the trunk's surface."""
    s = height_m / hits.ACTOR_HEIGHT_M
    if target == "trunk":
        return (hits.CAPSULES[0][3] + hits.CAPSULES[3][3]) * s
    return INTERCEPT_M * s


def meeting_point(
    p0: NDArray[np.float64], aim_m: NDArray[np.float64], point: NDArray[np.float64],
    short_m: float = INTERCEPT_M,
) -> NDArray[np.float64]:  # fmt: skip
    """``(3,)`` where a forearm at ``point`` meets the path from ``p0`` to ``aim_m``: the
    path's point nearest it, between ``p0`` and ``short_m`` short of the aim."""
    way = aim_m - p0
    length = max(float(np.linalg.norm(way)), 1e-9)
    u = float((point - p0) @ way) / length
    return p0 + float(np.clip(u, 0.0, max(length - short_m, 0.0))) * way / length


def trunk_clear_m(c: Cover, p0: NDArray[np.float64], v: NDArray[np.float64]) -> float:
    """How far the line through ``p0`` along ``v`` passes outside ``c``'s trunk capsules
    and a fist's radius (inf without them): the capsules sampled at ``TRUNK_SAMPLES``."""
    if c.trunk_m is None or c.trunk_radius_m is None:
        return float("inf")
    u = np.linspace(0.0, 1.0, TRUNK_SAMPLES)[None, :, None]
    pts = c.trunk_m[:, :1] + u * (c.trunk_m[:, 1:] - c.trunk_m[:, :1])  # (C, S, 3)
    vv = max(float(v @ v), 1e-12)
    off = pts - p0
    perp = off - (off @ v)[..., None] / vv * v
    gaps = np.linalg.norm(perp, axis=-1).min(axis=1) - c.trunk_radius_m - hits.LIMB_RADIUS_M
    return float(gaps.min())


def _fit(
    c: Cover, p0: NDArray[np.float64], v: NDArray[np.float64], gap_m: float,
    aim_m: NDArray[np.float64], short_m: float,
) -> Fit | None:  # fmt: skip
    if c.defence == "block":
        assert c.forearm_m is not None
        offset = meeting_point(p0, aim_m, c.forearm_m, short_m) - c.forearm_m
        size = float(np.linalg.norm(offset))
        cost = c.cover_s + FIT_COST_S_M * size
        return Fit(c, offset, cost, 0.0) if size <= MAX_FIT_M else None
    clear = min(float(np.linalg.norm(nearest_on_path(p0, v, c.head_m) - c.head_m)) - gap_m,
                trunk_clear_m(c, p0, v))  # fmt: skip
    cost = c.cover_s + EVADE_COST_S
    return Fit(c, np.zeros(3), cost, clear) if clear >= CLEAR_M else None


def choose(
    covers: list[Cover],
    target: str,
    pos_m: NDArray[np.float64],
    vel_m_s: NDArray[np.float64],
    gap_m: float,
    aim_m: NDArray[np.float64],
    short_m: float = INTERCEPT_M,
) -> Fit | None:
    """The best defence against a strike at ``pos_m`` moving along ``vel_m_s`` towards
    ``aim_m`` (``(3,)`` each, root frame: where its path passes nearest the target) aimed
    at ``target`` ("head" or "trunk"). ``gap_m``: the head's radius plus the fist's, on
    this character; ``short_m``: how far short of the aim a forearm meets the fist
    (``intercept_m``)."""
    zone = ZONE_OF_TARGET.get(target)
    fits = [
        f
        for c in covers
        if c.zone == zone and (c.defence == "block" or zone == "head")
        for f in [_fit(c, pos_m, vel_m_s, gap_m, aim_m, short_m)]
        if f is not None
    ]
    return min(fits, key=lambda f: f.cost) if fits else None
