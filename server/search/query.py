"""The search (paper 3.2.3, figure 5) and its exhaustive reference.

Clustered: nearest centroids (Kovar distance to q_r) -> their leaves of the ordered
strike -> the leaves' ``similar`` links -> drop poses whose strike box lacks c_r ->
minimise eq. 6, ``d = w_q d_q + w_c d_c``. Exhaustive: the same cost and the same
eligibility (order filter, box rule) over every pose of every clip.

Costs are metres at the actor's scale: ``d_q`` is the weighted RMS distance between
the aligned posture clouds, ``d_c`` the least distance from the aligned strike path
(from the start frame on) to c_r. The path is aligned by the same yaw and floor
shift that matches the start pose to the current posture, so d_c is where the
strike would really pass once played from there.

Both walk their candidates best posture first and stop when ``w_q d_q`` alone exceeds
the best total: exact, since ``d_c >= 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from server.search.align import Alignment, inverse_transform, transform
from server.search.clips import ORDERS, parse_order
from server.search.database import Database
from server.search.result import SearchConfig, SearchResult

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


def scale_target(
    target_m: NDArray[np.floating], actor_height_m: float, character_height_m: float
) -> F64:
    """Eq. 1: ``c_r = c * size_a / size_c`` (the target brought to the actor's size)."""
    if not (actor_height_m > 0 and character_height_m > 0):
        raise ValueError("heights must be positive")
    return np.asarray(target_m, dtype=np.float64) * (actor_height_m / character_height_m)


def _check(posture: NDArray[np.floating], db: Database, order: int) -> F64:
    if not len(db.order_poses[order]):
        raise ValueError(f"the database has no clip for {ORDERS[order]}")
    q = np.asarray(posture, dtype=np.float64)
    if q.shape != db.poses.shape[1:] or not np.all(np.isfinite(q)):
        raise ValueError(f"posture must be finite with shape {db.poses.shape[1:]}, got {q.shape}")
    return q


def _in_box(box: NDArray[np.float32], c: F64, margin_m: float) -> NDArray[np.bool_]:
    return np.all((box[..., 0, :] - margin_m <= c) & (c <= box[..., 1, :] + margin_m), axis=-1)


def eligible(db: Database, rows: I64, c_r: F64, margin_m: float = 0.0) -> NDArray[np.bool_]:
    """Box rule per pose: its clip's box and its own remaining-path box hold c_r."""
    clip_ok = _in_box(db.clip_box_m[db.pose_clip[rows]], c_r, margin_m)
    return clip_ok & _in_box(db.pose_box_m[rows], c_r, margin_m)


def _eligible_anywhere(db: Database, order: int, c_r: F64, margin_m: float) -> I64:
    clips = db.order_clips[order]
    clips = clips[_in_box(db.clip_box_m[clips], c_r, margin_m)]
    first = np.searchsorted(db.pose_clip, clips)
    last = np.searchsorted(db.pose_clip, clips, side="right")
    rows = np.concatenate(
        [np.arange(a, b) for a, b in zip(first, last, strict=True)] or [np.zeros(0, np.int64)]
    )
    return rows[eligible(db, rows, c_r, margin_m)]


def _take(a: Alignment, sel: I64) -> Alignment:
    return Alignment(a.yaw_rad[sel], a.x0[sel], a.z0[sel], a.cost[sel])


def strike_distance(db: Database, rows: I64, c_r: F64, al: Alignment) -> tuple[F64, I64]:
    """``(n,)`` least distance from each row's aligned hit path to c_r, and its frame."""
    h = db.actor_height_m
    local = inverse_transform(c_r, al.yaw_rad, al.x0 * h, al.z0 * h)
    root = db.pose_root[rows]
    target = transform(local, root[:, 0], root[:, 1], root[:, 2]).astype(np.float32)
    clip = db.pose_clip[rows]
    offset = (db.pose_frame[rows] - db.clip_first[clip]).astype(np.int64)
    diff = db.hit_path_m[clip] - target[:, None, :]
    d2 = np.einsum("nlk,nlk->nl", diff, diff)
    d2[np.arange(d2.shape[1])[None, :] < offset[:, None]] = np.inf
    j = np.argmin(d2, axis=1)
    return np.sqrt(d2[np.arange(len(rows)), j].astype(np.float64)), db.clip_first[clip] + j


@dataclass
class _Best:
    cost: float = np.inf
    row: int = -1
    d_q: float = 0.0
    d_c: float = 0.0
    hit: int = 0
    yaw: float = 0.0
    x0: float = 0.0
    z0: float = 0.0


def _evaluate(db: Database, q: F64, c_r: F64, rows: I64, cfg: SearchConfig, prune: bool) -> _Best:
    al = db.pose_bank.align(q, rows)
    d_q = np.sqrt(al.cost) * db.actor_height_m
    ranked = np.argsort(d_q, kind="stable") if prune else np.arange(len(rows))
    best, start, size = _Best(), 0, 256
    while start < len(rows):
        sel = ranked[start : start + size]
        if prune and cfg.w_q * d_q[sel[0]] >= best.cost:
            break
        d_c, hit = strike_distance(db, rows[sel], c_r, _take(al, sel))
        cost = cfg.w_q * d_q[sel] + cfg.w_c * d_c
        i = int(np.argmin(cost))
        if cost[i] < best.cost:
            k = sel[i]
            best = _Best(float(cost[i]), int(rows[k]), float(d_q[k]), float(d_c[i]), int(hit[i]),
                         float(al.yaw_rad[k]), float(al.x0[k]), float(al.z0[k]))  # fmt: skip
        start, size = start + size, size * 4
    return best


def _result(db: Database, b: _Best, c_r: F64, reachable: bool, n: int, pruned: int) -> SearchResult:
    clip = int(db.pose_clip[b.row])
    phi, ox, oz = db.pose_root[b.row]
    yaw = b.yaw - phi
    shift = transform(np.array([ox, 0.0, oz]), yaw, 0.0, 0.0)
    h = db.actor_height_m
    return SearchResult(
        clip=db.clips[clip].name, clip_index=clip, start_frame=int(db.pose_frame[b.row]),
        hit_frame=b.hit, contact_frame=db.clips[clip].contact_frame, cost=b.cost, d_q=b.d_q,
        d_c=b.d_c, reachable=reachable, candidates=n, pruned_by_box=pruned,
        align_yaw_rad=float(np.angle(np.exp(1j * yaw))),
        align_translation_m=(b.x0 * h - float(shift[0]), 0.0, b.z0 * h - float(shift[2])),
        target_actor_m=(float(c_r[0]), float(c_r[1]), float(c_r[2])),
    )  # fmt: skip


def _candidates(db: Database, q: F64, order: int, c_r: F64, cfg: SearchConfig) -> tuple[I64, I64]:
    """Leaves of the nearest clusters plus their links, until enough pass the box rule.

    Returns all gathered candidates and the eligible ones among them.
    """
    ranked = np.argsort(db.centroid_bank.align(q).cost)[: cfg.max_clusters]
    seen: list[I64] = []
    good: list[I64] = []
    n_good = 0
    for g in ranked:
        leaves = db.leaves(int(g), order).astype(np.int64)
        links = db.similar[leaves].ravel()
        rows: I64 = np.concatenate((leaves, links[links >= 0])).astype(np.int64)
        ok = rows[eligible(db, rows, c_r, cfg.box_margin_m)]
        seen.append(rows)
        good.append(ok)
        n_good += len(ok)
        if n_good >= cfg.min_candidates:
            break
    return np.unique(np.concatenate(seen)), np.unique(np.concatenate(good))


def search(
    db: Database, order: str, target_m: NDArray[np.floating], posture: NDArray[np.floating],
    character_height_m: float, config: SearchConfig = SearchConfig(),  # noqa: B008 - frozen
) -> SearchResult:  # fmt: skip
    """The clustered search.

    Args:
        order: ``"kick-left"``, ``"kick-right"``, ``"punch-left"`` or ``"punch-right"``.
        target_m: ``(3,)`` target c in the fighter's root frame, metres.
        posture: ``(P, 3)`` current posture q_r (``features.posture`` of the character).
        character_height_m: size_c of eq. 1.
    """
    o = parse_order(order)
    q = _check(posture, db, o)
    c_r = scale_target(target_m, db.actor_height_m, character_height_m)
    rows, chosen = _candidates(db, q, o, c_r, config)
    pruned, reachable = int(len(rows) - len(chosen)), True
    if not len(chosen):
        # the box rule must not lose a reachable target the clusters missed
        chosen = _eligible_anywhere(db, o, c_r, config.box_margin_m)
        reachable = bool(len(chosen))
        chosen = chosen if reachable else (rows if len(rows) else db.order_poses[o])
    best = _evaluate(db, q, c_r, chosen, config, prune=True)
    return _result(db, best, c_r, reachable, len(rows), pruned)


def search_exhaustive(
    db: Database, order: str, target_m: NDArray[np.floating], posture: NDArray[np.floating],
    character_height_m: float, config: SearchConfig = SearchConfig(),  # noqa: B008 - frozen
    prune: bool = True,
) -> SearchResult:  # fmt: skip
    """The reference: same cost and eligibility over every pose (``prune``: exact early stop)."""
    o = parse_order(order)
    q = _check(posture, db, o)
    c_r = scale_target(target_m, db.actor_height_m, character_height_m)
    rows = db.order_poses[o]
    ok = eligible(db, rows, c_r, config.box_margin_m)
    reachable = bool(ok.any())
    best = _evaluate(db, q, c_r, rows[ok] if reachable else rows, config, prune)
    return _result(db, best, c_r, reachable, len(rows), int(len(rows) - ok.sum()))
