"""Generated libraries for the search benchmark: perturbed, mirrored, time-warped copies.

Copies are made on the search features (``ClipFeatures``), not on BVH motions, so a
1000x library costs seconds: mirroring flips X and swaps the left and right roles and
the side; time-warping resamples every array along a monotone warp; the perturbation
turns and stretches the strike path about the clip's start and jitters the posture
points by a constant offset.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from sparring.server.search.clips import ClipFeatures
from sparring.server.search.features import MIRROR

F64 = NDArray[np.float64]
_OTHER = {"left": "right", "right": "left"}


def mirrored(c: ClipFeatures) -> ClipFeatures:
    flip = np.array([-1.0, 1.0, 1.0])
    roots = c.roots * np.array([-1.0, -1.0, 1.0])
    side = _OTHER.get(c.side or "", c.side)
    joint = c.strike_joint.replace("Left", "\0").replace("Right", "Left").replace("\0", "Right")
    return ClipFeatures(
        f"{c.name}~m", c.kind, side, joint, c.contact_frame,
        c.poses[:, MIRROR] * flip, roots, c.strike_m * flip,
    )  # fmt: skip


def _resample(a: F64, u: F64) -> F64:
    i = np.clip(np.floor(u).astype(int), 0, len(a) - 2) if len(a) > 1 else np.zeros(len(u), int)
    f = (u - i).reshape(-1, *([1] * (a.ndim - 1)))
    return a[i] * (1 - f) + a[np.minimum(i + 1, len(a) - 1)] * f


def time_warped(c: ClipFeatures, rate: float, gamma: float) -> ClipFeatures:
    """Frame count times ``rate``; ``gamma`` != 1 speeds the start and slows the end (or back)."""
    n = max(2, round(c.n_frames * rate))
    u = (c.n_frames - 1) * np.linspace(0.0, 1.0, n) ** gamma
    roots = c.roots.copy()
    roots[:, 0] = np.unwrap(roots[:, 0])
    contact = c.contact_frame
    if contact >= 0:
        contact = int(np.clip(np.searchsorted(u, contact), 0, n - 1))
    return ClipFeatures(
        f"{c.name}~w", c.kind, c.side, c.strike_joint, contact,
        _resample(c.poses, u), _resample(roots, u), _resample(c.strike_m, u),
    )  # fmt: skip


def perturbed(c: ClipFeatures, rng: np.random.Generator, jitter: float = 0.008) -> ClipFeatures:
    """Strike path turned by up to 8 degrees and stretched by up to 6 %, posture jittered."""
    yaw, stretch = rng.uniform(-0.14, 0.14), 1.0 + rng.uniform(-0.06, 0.06, size=3)
    o = np.array([c.roots[0, 1], 0.0, c.roots[0, 2]])
    d = (c.strike_m - o) * stretch
    cs, sn = np.cos(yaw), np.sin(yaw)
    path = (
        np.stack((d[:, 0] * cs + d[:, 2] * sn, d[:, 1], -d[:, 0] * sn + d[:, 2] * cs), axis=1) + o
    )
    poses = c.poses + rng.normal(0.0, jitter, size=c.poses.shape[1:])
    return ClipFeatures(
        c.name, c.kind, c.side, c.strike_joint, c.contact_frame, poses, c.roots, path
    )


def copy_of(c: ClipFeatures, rng: np.random.Generator, index: int) -> ClipFeatures:
    """One random variant of ``c`` (half of them mirrored), named ``<name>#<index>...``."""
    v = mirrored(c) if rng.random() < 0.5 else c
    v = time_warped(v, rng.uniform(0.8, 1.25), rng.uniform(0.85, 1.15))
    v = perturbed(v, rng)
    return ClipFeatures(f"{v.name}#{index}", v.kind, v.side, v.strike_joint, v.contact_frame,
                        v.poses, v.roots, v.strike_m)  # fmt: skip


def library(base: Sequence[ClipFeatures], factor: int, seed: int = 0) -> list[ClipFeatures]:
    """The base clips plus ``factor - 1`` variants of each (``factor`` times the size)."""
    rng = np.random.default_rng(seed)
    out = list(base)
    for k in range(1, factor):
        out.extend(copy_of(c, rng, k) for c in base)
    return out
