"""Foot contacts: detect them on the source, plan where the character's feet stand.

Planning happens once per clip and character (at strike start, off the tick): a
contact's anchor is where the scaled ball of the foot lands (or where the current
motion already has it), held for the whole contact so the foot neither slides nor
floats, with minimum-jerk weights over a few frames either side so the foot joins
and leaves its free, scaled path without a pop.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sparring.server.adapt import body as bd
from sparring.server.adapt import vec
from sparring.server.adapt.body import Body
from sparring.server.adapt.decode import FootTargets

Array = NDArray[np.float64]
CONTACT_HEIGHT_M = 0.035
CONTACT_SPEED_M_S = 0.35
RAMP_FRAMES = 4
GAP_FRAMES = 3
BALL_HEIGHT_M = 0.09  # a still foot up on its ball (a front kick's support) is planted
BALL_SPEED_M_S = 0.25
FOOT_FLOOR_M = 0.06  # one foot's floor at most this far above the other's (see detect)
STEP_M = 0.04  # a support foot's lift that moves it further than this is a step (hop, skip)
#: A foot whose ball sits this much less far under its ankle than on a flat foot is pitched
#: toes-up: it stands on its heel (``decode`` raises it so) and turns about it.
TOES_UP_M = 0.005


def detect(
    toe_base_m: Array,
    dt_s: float,
    height_m: float = CONTACT_HEIGHT_M,
    speed_m_s: float = CONTACT_SPEED_M_S,
) -> NDArray[np.bool_]:
    """``(F, 2)`` planted flags from ``(F, 2, 3)`` ball-of-foot positions: low above
    the foot's own floor and slow horizontally, or a little higher (the heel up, the
    foot on its ball) and still; short lifts closed.

    Captures put their floor anywhere near 0, and not at the same height under each
    foot: a marker set can rest one ball of the foot 4-5 cm above the other's
    (accad-male2's left foot in the push kicks), which one floor for both would never
    see planted. Each foot's floor is its own lowest point, at most ``FOOT_FLOOR_M``
    above the lowest of both (a foot never put down is not planted at its lowest)."""
    lowest = np.min(toe_base_m[..., 1], axis=-2)  # (2,) per foot
    floor = np.minimum(lowest, np.min(lowest) + FOOT_FLOOR_M)
    above = toe_base_m[..., 1] - floor
    step = np.diff(toe_base_m[..., [0, 2]], axis=0)
    v = np.linalg.norm(step, axis=-1) / dt_s
    speed = np.concatenate((v[:1], np.maximum(v[1:], v[:-1]), v[-1:]), axis=0)
    flat = (above < height_m) & (speed < speed_m_s)
    ball = (above < BALL_HEIGHT_M) & (speed < BALL_SPEED_M_S)  # heel up, on the ball
    return fill_gaps(np.asarray(flat | ball), toe_base_m=toe_base_m)


def fill_gaps(
    planted: NDArray[np.bool_], max_gap: int = GAP_FRAMES, toe_base_m: Array | None = None
) -> NDArray[np.bool_]:
    """Contacts with lifts of at most ``max_gap`` frames closed (mocap jitter, not steps);
    given the balls of the feet ``(F, 2, 3)``, only lifts that come down within ``STEP_M``
    of where they left: ACCAD's roundhouse steps its support foot 12 cm in two frames, and
    holding it through them let it slide there along the floor afterwards."""
    _, nxt = _runs(planted)
    last = _last_planted(planted)
    n = planted.shape[0]
    idx = np.arange(n)[:, None]
    inside = (last >= 0) & (nxt < n) & (nxt - last - 1 <= max_gap)
    if toe_base_m is not None:
        xz, side = toe_base_m[..., [0, 2]], np.arange(2)[None, :]
        moved = xz[np.minimum(nxt, n - 1), side] - xz[np.maximum(last, 0), side]
        inside &= np.linalg.norm(moved, axis=-1) <= STEP_M
    return planted | (inside & (idx > last) & (idx < nxt))


def _runs(planted: NDArray[np.bool_]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Per frame (``(F, 2)``): start of the current or previous contact run (-1 if none),
    and start of the next run at or after the frame (F if none)."""
    n = planted.shape[0]
    idx = np.arange(n)[:, None]
    start = planted & ~np.vstack((np.zeros((1, 2), bool), planted[:-1]))
    prev = np.maximum.accumulate(np.where(start, idx, -1), axis=0)
    nxt = np.minimum.accumulate(np.where(start, idx, n)[::-1], axis=0)[::-1]
    return prev, nxt


def _last_planted(planted: NDArray[np.bool_]) -> NDArray[np.int64]:
    idx = np.arange(planted.shape[0])[:, None]
    return np.maximum.accumulate(np.where(planted, idx, -1), axis=0)


def hold_support(
    planted: NDArray[np.bool_], free_toe_base_m: Array, side: int, first: int, last: int,
    step_m: float = STEP_M,
) -> NDArray[np.bool_]:
    """``planted`` ``(F, 2)`` with foot ``side`` held from ``first`` to ``last`` (a strike's
    support), except across lifts in which the capture moves it: where the scaled free
    ball of the foot (``(..., F, 2, 3)``, any character's) lands more than ``step_m`` from
    where it left, horizontally, the performer hopped, skipped or stepped in, and pinning
    the foot through it would pull the hips down to the foot left behind."""
    out = planted.copy()
    held = out[first : last + 1, side]
    runs = np.flatnonzero(np.diff(np.concatenate(([1], held.astype(np.int8), [1]))))
    xz = free_toe_base_m[..., first : last + 1, side, :][..., [0, 2]]
    for a, b in zip(runs[::2], runs[1::2], strict=True):  # lifts [a, b) inside the window
        before, after = max(a - 1, 0), min(b, held.size - 1)
        moved = np.linalg.norm(xz[..., after, :] - xz[..., before, :], axis=-1)
        if np.max(moved) <= step_m:
            held[a:b] = True
    return out


def weights_and_anchors(
    planted: NDArray[np.bool_], ramp: int = RAMP_FRAMES
) -> tuple[Array, NDArray[np.int64]]:
    """``(F, 2)`` planted weights in [0, 1] and the frame each weight anchors to."""
    n = planted.shape[0]
    prev, nxt = _runs(planted)
    last = _last_planted(planted)
    idx = np.arange(n)[:, None]
    after = np.where(last >= 0, idx - last, n)  # frames since the last planted frame
    before = nxt - idx  # frames until the next contact starts
    w_after = vec.smoothstep5(1.0 - after / (ramp + 1.0))
    w_before = vec.smoothstep5(1.0 - before / (ramp + 1.0))
    use_next = (before < after) | (prev < 0)
    anchor = np.where(planted, prev, np.where(use_next, np.minimum(nxt, n - 1), prev))
    w = np.where(planted, 1.0, np.where(use_next, w_before, w_after))
    return np.where(anchor >= 0, w, 0.0), np.maximum(anchor, 0)


def plan(
    free_toe_base_m: Array,
    planted: NDArray[np.bool_],
    start_m: Array | None = None,
    ramp: int = RAMP_FRAMES,
    heel_m: Array | None = None,
    on_heel: NDArray[np.bool_] | None = None,
) -> FootTargets:
    """Foot targets for a clip: ``free_toe_base_m`` ``(..., F, 2, 3)`` is the scaled,
    uncorrected ball of each foot on the character(s); ``start_m`` ``(..., 2, 3)``, if
    given, is where the current motion has the feet: a contact under way at frame 0
    stays there (so the strike starts from the planted feet it was blended from).
    ``heel_m`` ``(..., F, 2, 3)`` (the free ankles) and ``on_heel`` (``heel_pivots``), if
    given: a planted foot standing on its heel turns about the heel, not the ball."""
    w, anchor = weights_and_anchors(planted, ramp)
    side = np.arange(2)[None, :]
    pos = free_toe_base_m[..., anchor, side, :]
    if start_m is not None:
        first = planted[0][None, :] & (anchor == 0)
        pos = np.where(first[..., None], np.asarray(start_m)[..., None, :, :], pos)
    if heel_m is not None and on_heel is not None:
        pos = pos + _turned_on_heels(free_toe_base_m, heel_m, on_heel, planted, anchor)
    return FootTargets(pos, np.broadcast_to(w, pos.shape[:-1]))


def heel_pivots(gpos_m: Array, body: Body) -> NDArray[np.bool_]:
    """``(..., F, 2)`` whether each foot of free poses ``(..., F, J, 3)`` on ``body`` is
    pitched toes-up (``TOES_UP_M``), so that a planted one turns on its heel."""
    drop = gpos_m[..., bd.FEET, 1] - gpos_m[..., bd.TOE_BASES, 1]
    flat = -bd.rest_dirs()[bd.TOE_BASES, 1] * body.bone_m[..., bd.TOE_BASES]
    return np.asarray(drop < flat - TOES_UP_M)  # body broadcasts as in decode: (C, 1) or ()


def _turned_on_heels(
    ball_m: Array, heel_m: Array, on_heel: NDArray[np.bool_], planted: NDArray[np.bool_],
    anchor: NDArray[np.int64],
) -> Array:
    """``(..., F, 2, 3)`` how far, horizontally, each planted ball moves from its anchor as
    the foot turns on its heel (the free foot's heel-to-ball change, on frames it stands on
    its heel; nothing while it stands on its ball), held from the contact's last frame on."""
    rel = (ball_m - heel_m) * np.array([1.0, 0.0, 1.0])
    turn = np.zeros(np.broadcast_shapes(rel.shape, (*on_heel.shape, 3)))
    turn[..., 1:, :, :] = np.where(on_heel[..., 1:, :, None], np.diff(rel, axis=-3), 0.0)
    total = np.cumsum(turn, axis=-3)
    idx = np.arange(planted.shape[0])[:, None]
    end = np.maximum(np.minimum(idx, _last_planted(planted)), anchor)
    side = np.arange(2)[None, :]
    return np.asarray(total[..., end, side, :] - total[..., anchor, side, :])


def toe_bases(gpos_m: Array) -> Array:
    """``(..., 2, 3)`` balls of the feet from joint positions."""
    return gpos_m[..., bd.TOE_BASES, :]
