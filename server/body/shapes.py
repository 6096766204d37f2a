"""Signed distances of the few solids a body is modelled from, vectorised over points.

A body is a smooth union of these solids in the skeleton's rest pose (a T-pose facing +Z):
tapered limbs with an elliptical section, ellipsoids and rounded boxes. Each solid belongs
to the joint whose rotation moves it (its *owner*), which later seeds the skin weights, and
carries a paint (what it is dressed in). Distances are metres, negative inside. The limb
and ellipsoid distances are the usual first-order approximations: exact on the surface,
a little off away from it, which is all surface extraction and blending need.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

LIMB, ELLIPSOID, BOX = "limb", "ellipsoid", "box"


@dataclass(frozen=True, eq=False)
class Solid:
    """One solid of the body.

    Attributes:
        kind: ``"limb"`` (a to b, radii ra to rb, section squashed to ``depth`` times the
            radius along ``flat``), ``"ellipsoid"`` (centre a, semi-axes ``size`` along the
            world axes) or ``"box"`` (centre a, half-sizes ``size``, edges rounded by ra).
        owner: index of the joint that moves it.
        paint: what it is dressed in (``gi``, ``skin``, ``head``, ``belt``...); a limb may
            change paint at ``split`` (0..1 along a to b) to ``paint_after``.
        blend_m: how far it melts into the solids before it (smooth union radius).
    """

    kind: str
    owner: int
    a: Array
    b: Array = field(default_factory=lambda: np.zeros(3))
    ra: float = 0.0
    rb: float = 0.0
    size: Array = field(default_factory=lambda: np.ones(3))
    flat: Array = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    depth: float = 1.0
    paint: str = "gi"
    split: float = 1.0
    paint_after: str = "skin"
    blend_m: float = 0.02

    def __post_init__(self) -> None:
        for name in ("a", "b", "size", "flat"):
            v = np.asarray(getattr(self, name), dtype=np.float64)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ValueError(f"solid {name} must be 3 finite numbers, got {v!r}")
            object.__setattr__(self, name, v)
        if self.kind not in (LIMB, ELLIPSOID, BOX):
            raise ValueError(f"unknown solid kind {self.kind!r}")

    def distance(self, p: Array) -> Array:
        """``(...,)`` signed distance of points ``p`` ``(..., 3)``."""
        if self.kind == LIMB:
            return _limb(self, p)[0]
        if self.kind == ELLIPSOID:
            return _ellipsoid(self, p)
        return _box(self, p)

    def along(self, p: Array) -> Array:
        """``(...,)`` where points lie along a limb, 0 at a to 1 at b (0 for other kinds)."""
        if self.kind != LIMB:
            return np.zeros(p.shape[:-1])
        return _limb(self, p)[1]

    def bounds(self) -> tuple[Array, Array]:
        """Lower and upper corners of a box holding the solid, metres."""
        if self.kind == LIMB:
            r = max(self.ra, self.rb)
            return np.minimum(self.a, self.b) - r, np.maximum(self.a, self.b) + r
        return self.a - self.size, self.a + self.size


def _limb(s: Solid, p: Array) -> tuple[Array, Array]:
    ab = s.b - s.a
    t = np.clip(((p - s.a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    v = p - (s.a + t[..., None] * ab)
    across = (v @ s.flat)[..., None] * s.flat
    v = v - across + across / s.depth  # a squashed section is a round one, stretched
    r = s.ra + (s.rb - s.ra) * t
    return (np.linalg.norm(v, axis=-1) - r) * min(1.0, s.depth), t


def _ellipsoid(s: Solid, p: Array) -> Array:
    k = np.linalg.norm((p - s.a) / s.size, axis=-1)
    return (k - 1.0) * float(s.size.min())


def _box(s: Solid, p: Array) -> Array:
    q = np.abs(p - s.a) - (s.size - s.ra)
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    return outside + np.minimum(q.max(axis=-1), 0.0) - s.ra


def smooth_min(a: Array, b: Array, k: float) -> Array:
    """Polynomial smooth minimum: ``min(a, b)`` with the crease rounded over ``k`` metres."""
    if k <= 0.0:
        return np.minimum(a, b)
    h = np.maximum(k - np.abs(a - b), 0.0) / k
    return np.minimum(a, b) - h * h * k * 0.25


def body_field(solids: list[Solid] | tuple[Solid, ...], p: Array) -> Array:
    """``(N,)`` signed distance of the whole body at points ``p`` ``(N, 3)`` (solids blended
    in order). Each solid is only evaluated within its blend distance of its bounds, which
    changes nothing near the surface (the only place the mesher asks) and saves most of it."""
    out = np.full(p.shape[0], np.inf)
    for s in solids:
        lo, hi = s.bounds()
        near = np.flatnonzero(np.all((p >= lo - s.blend_m) & (p <= hi + s.blend_m), axis=1))
        out[near] = smooth_min(out[near], s.distance(p[near]), s.blend_m)
    return out


def distances(solids: list[Solid] | tuple[Solid, ...], p: Array) -> Array:
    """``(..., S)`` each solid's own signed distance."""
    return np.stack([s.distance(p) for s in solids], axis=-1)
