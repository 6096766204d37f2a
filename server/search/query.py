"""The search (paper 3.2.3, figure 5) and its exhaustive reference.

Clustered, figure 5 with bounds: q_r against every centroid (Kovar distance) -> the
leaves of the ordered strike, one (order, cluster) group at a time -> drop poses
whose strike box lacks c_r -> minimise eq. 6, ``d = w_q d_q + w_c d_c`` -> the best
pose's ``similar`` links. The paper searches the nearest cluster only; that misses
optima whose target distance outweighs a farther posture (the colleague's first
version: 85 % within 5 % at 1000x). Here each group carries an exact lower bound of
its cost (``_group_bounds``: a posture term from the group's radius, Kovar's
distance being a metric, and a target term from the group's paths in the cluster's
common frame), groups whose union box lacks c_r are dropped whole, and the walk
takes the likeliest groups first until every remaining bound reaches the best cost
found: the answer is then exact (``SearchResult.proven``). A budget
(``SearchConfig.max_poses``) may stop it earlier; the best leaf's ``similar`` links
are then followed across the cluster boundaries the walk did not cross, and the
answer is near-optimal only (the benchmark measures how near). An order with no
more leaves than the first batch is evaluated in one batch, as the walk would.

Exhaustive: the same cost and the same eligibility (order filter, box rule) over
every pose of every clip, no clusters, no links; exact.

Costs are metres at the actor's scale: ``d_q`` is the weighted RMS distance between
the aligned posture clouds, ``d_c`` the least distance from the aligned strike path
(from the start frame on) to c_r. The path is aligned by the same yaw and floor
shift that matches the start pose to the current posture, so d_c is where the
strike would really pass once played from there.

Both evaluate a batch's candidates by their own exact bound (``w_q d_q`` plus the
distance from c_r to the pose's path box) and read the paths only while that bound
is under the best total.

Frames: the target and the posture are in the fighter's root frame (``features``:
origin on the floor under the pelvis, +Z where the fighter faces); each pose's box
is in its own root frame, whose +Z is its clip's facing. So "straight ahead" is the
same direction for the query, the box rule and every clip.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.search.align import Alignment, inverse_transform, transform
from sparring.server.search.clips import ORDERS, parse_order
from sparring.server.search.database import Database
from sparring.server.search.result import SearchConfig, SearchResult
from sparring.server.search.threads import one_blas_thread

F32 = NDArray[np.float32]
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


def _in_box6(box6: NDArray[np.float32], c: F64, margin_m: float) -> NDArray[np.bool_]:
    """``_in_box`` on ``SearchIndex.box6`` rows."""
    key = np.concatenate((c, -c)).astype(np.float32) + np.float32(margin_m)
    return np.all(box6 <= key, axis=1)


def eligible(db: Database, rows: I64, c_r: F64, margin_m: float = 0.0) -> NDArray[np.bool_]:
    """Box rule per pose (database pose indices): its clip's box and its own
    remaining-path box hold c_r. The clip's box is the union of its poses' boxes, so the
    search tests the pose box alone (``SearchIndex.box``): the same rule."""
    clip_ok = _in_box(db.clip_box_m[db.pose_clip[rows]], c_r, margin_m)
    return clip_ok & _in_box(db.pose_box_m[rows], c_r, margin_m)


def _take(a: Alignment, sel: I64) -> Alignment:
    return Alignment(a.yaw_rad[sel], a.x0[sel], a.z0[sel], a.cost[sel])


def _box_distance(box: NDArray[np.float32], p: F64) -> F64:
    """``(n,)`` distance from points ``(n, 3)`` to boxes ``(n, 2, 3)`` (0 inside)."""
    gap = np.maximum(np.maximum(box[:, 0] - p, p - box[:, 1]), 0.0)
    return np.sqrt(np.einsum("nk,nk->n", gap, gap))


def _local_target(db: Database, c_r: F64, al: Alignment) -> F64:
    """c_r in each aligned pose's root frame (the alignment maps that frame onto q_r's)."""
    h = db.actor_height_m
    return inverse_transform(c_r, al.yaw_rad, al.x0 * h, al.z0 * h)


def _path_distance(db: Database, clip: I64, offset: I64, root: F64, local: F64) -> F32:
    """``(n, L)`` squared distances from each hit path to its ``local`` target (c_r in
    the pose's root frame), inf before the pose's own frame (``offset``)."""
    target = transform(local, root[:, 0], root[:, 1], root[:, 2]).astype(np.float32)
    planes = db.index.path_planes[clip]
    d2 = planes[:, 0] - target[:, 0, None]
    d2 *= d2
    for k in (1, 2):
        e = planes[:, k] - target[:, k, None]
        e *= e
        d2 += e
    d2[np.arange(d2.shape[1])[None, :] < offset[:, None]] = np.inf
    return d2


def _nearest(db: Database, clip: I64, d2: F32) -> tuple[F64, I64]:
    """Least distance of each row of ``d2`` and the clip frame where it is reached."""
    j = np.argmin(d2, axis=1)
    return np.sqrt(d2[np.arange(len(j)), j].astype(np.float64)), db.clip_first[clip] + j


def strike_distance(db: Database, rows: I64, c_r: F64, al: Alignment) -> tuple[F64, I64]:
    """``(n,)`` least distance from each pose's aligned hit path to c_r, and its frame
    (``rows``: database pose indices; ``al``: their alignments onto q_r)."""
    clip = db.pose_clip[rows].astype(np.int64)
    offset = (db.pose_frame[rows] - db.clip_first[clip]).astype(np.int64)
    d2 = _path_distance(db, clip, offset, db.pose_root[rows], _local_target(db, c_r, al))
    return _nearest(db, clip, d2)


@dataclass
class _Best:
    """The best candidate so far; ``row`` is a ``SearchIndex`` row (-1: none yet)."""

    cost: float = np.inf
    row: int = -1
    d_q: float = 0.0
    d_c: float = 0.0
    hit: int = 0
    yaw: float = 0.0
    x0: float = 0.0
    z0: float = 0.0


def _evaluate(
    db: Database, q: F64, c_r: F64, rows: I64 | slice, cfg: SearchConfig, best: _Best,
    prune: bool = True,
) -> _Best:  # fmt: skip
    """Improve ``best`` with the index ``rows`` (indices or a slice).

    Each candidate's exact bound ``w_q d_q + w_c * (distance from c_r, in its root
    frame, to its remaining-path box)`` orders the evaluation and ends it (``prune``):
    the path itself is read only for candidates whose bound beats the best so far.
    """
    ix = db.index
    al = ix.bank.align(q, rows)
    absrows = np.arange(rows.start, rows.stop) if isinstance(rows, slice) else rows
    d_q = np.sqrt(al.cost) * db.actor_height_m
    local = _local_target(db, c_r, al)
    ranked = np.arange(len(d_q))
    if prune:
        lb = cfg.w_q * d_q + cfg.w_c * _box_distance(ix.box[absrows], local)
        ranked = ranked[lb < best.cost]
        ranked = ranked[np.argsort(lb[ranked], kind="stable")]
    start, size = 0, 128
    while start < len(ranked):
        sel = ranked[start : start + size]
        if prune and lb[sel[0]] >= best.cost:
            break
        r = absrows[sel]
        clip = ix.clip[r]
        d2 = _path_distance(db, clip, ix.offset[r], ix.root[r], local[sel])
        d_c, hit = _nearest(db, clip, d2)
        cost = cfg.w_q * d_q[sel] + cfg.w_c * d_c
        i = int(np.argmin(cost))
        if cost[i] < best.cost:
            k = sel[i]
            best = _Best(float(cost[i]), int(absrows[k]), float(d_q[k]), float(d_c[i]),
                         int(hit[i]), float(al.yaw_rad[k]), float(al.x0[k]),
                         float(al.z0[k]))  # fmt: skip
        start, size = start + size, size * 4
    return best


def _result(
    db: Database, b: _Best, c_r: F64, reachable: bool, n: int, pruned: int, exact: bool = True
) -> SearchResult:
    pose = int(db.index.pose[b.row])
    clip = int(db.pose_clip[pose])
    phi, ox, oz = db.pose_root[pose]
    yaw = b.yaw - phi
    shift = transform(np.array([ox, 0.0, oz]), yaw, 0.0, 0.0)
    h = db.actor_height_m
    return SearchResult(
        clip=db.clips[clip].name, clip_index=clip, start_frame=int(db.pose_frame[pose]),
        hit_frame=b.hit, contact_frame=db.clips[clip].contact_frame, cost=b.cost, d_q=b.d_q,
        d_c=b.d_c, reachable=reachable, candidates=n, pruned_by_box=pruned,
        align_yaw_rad=float(np.angle(np.exp(1j * yaw))),
        align_translation_m=(b.x0 * h - float(shift[0]), 0.0, b.z0 * h - float(shift[2])),
        target_actor_m=(float(c_r[0]), float(c_r[1]), float(c_r[2])), proven=exact,
    )  # fmt: skip


def _ranges(ptr: I64, groups: I64) -> I64:
    """The rows of ``groups``, concatenated (CSR ``ptr``)."""
    lo, n = ptr[groups], ptr[groups + 1] - ptr[groups]
    total = int(n.sum())
    if not total:
        return np.zeros(0, np.int64)
    base = np.repeat(lo - np.concatenate(([0], np.cumsum(n)[:-1])), n)
    return base + np.arange(total)


#: Float32 slack on the cluster bounds (units of the clouds, i.e. of the actor's
#: height): the banks' sums are float32.
BOUND_SLACK = 1e-3


@dataclass
class _Walk:
    """A clustered walk's result: the best pose, rows considered, rows the box dropped,
    eligible rows evaluated, and whether the bound proved the best optimal."""

    best: _Best
    seen: int = 0
    pruned: int = 0
    evaluated: int = 0
    exact: bool = True


def _group_bounds(
    db: Database, q: F64, order: int, c_r: F64, cfg: SearchConfig, box: bool
) -> tuple[I64, F64]:
    """Groups of ``order``, likeliest first, and for each the least exact cost bound of
    it and every group after it (the walk ends when that reaches the best cost).

    ``box``: only groups whose union box holds c_r. Posture: the triangle inequality
    (``index``). Target: align q_r onto the centroid; each pose's own alignment, seen
    in the cluster's common frame, turns about the same centroid by at most
    ``asin(sqrt(S_q) * radius / |A + iB|)`` (Cauchy-Schwarz on Kovar's sums, S_q the
    query's horizontal spread), which moves c_r by at most ``2 sin(turn / 2) * rho``;
    so ``d_c >= dist(c_r in the common frame, common box) - that``.
    """
    ix, h = db.index, db.actor_height_m
    k = ix.n_clusters
    gids = order * k + np.arange(k)
    live = np.diff(ix.group_ptr)[gids] > 0
    if box:
        live &= _in_box(ix.group_box[gids], c_r, cfg.box_margin_m)
    gids = gids[live]
    cl = gids - order * k
    al, mag, spread_q = db.centroid_bank.align_parts(q, cl)
    r = ix.group_radius[gids] + BOUND_SLACK
    lb_q = np.maximum(np.sqrt(al.cost) - r, 0.0) * h
    local = inverse_transform(c_r, al.yaw_rad, al.x0 * h, al.z0 * h)
    pbar = db.centroid_bank.centroid[cl] * h
    rho = np.hypot(local[:, 0] - pbar[:, 0], local[:, 2] - pbar[:, 1])
    sin_turn = np.sqrt(spread_q) * r / np.maximum(mag, 1e-12)
    chord = np.where(sin_turn < 1.0, 2.0 * np.sin(np.arcsin(np.minimum(sin_turn, 1.0)) / 2), 2.0)
    cbox = ix.common_box[gids]
    gap = np.maximum(np.maximum(cbox[:, 0] - local, local - cbox[:, 1]), 0.0)
    lb_c = np.maximum(np.linalg.norm(gap, axis=1) - chord * rho - BOUND_SLACK * h, 0.0)
    lb = cfg.w_q * lb_q + cfg.w_c * lb_c
    # walk order: the likely cost (centroid distance, box distance without the turn);
    # many bounds are 0, which alone would leave the walk in cluster order
    guess = cfg.w_q * np.sqrt(al.cost) * h + cfg.w_c * np.linalg.norm(gap, axis=1) + lb
    ranked = np.argsort(guess, kind="stable")
    return gids[ranked], np.minimum.accumulate(lb[ranked][::-1])[::-1]


def _allowed(db: Database, rows: I64, exclude: I64) -> I64:
    """``rows`` (index rows) whose clip is not in ``exclude`` (clip indices)."""
    return rows[~np.isin(db.index.clip[rows], exclude)] if len(exclude) else rows


def _links(
    db: Database, best: _Best, c_r: F64, cfg: SearchConfig, box: bool, exclude: I64
) -> I64:
    """Index rows of the best pose's ``similar`` links that pass the box rule (``box``)
    and whose clip is not excluded."""
    ix = db.index
    links = db.similar[int(ix.pose[best.row])]
    rows = _allowed(db, ix.row_of_pose[links[links >= 0]], exclude)
    rows = rows[rows >= 0]
    if box:
        rows = rows[_in_box(ix.box[rows], c_r, cfg.box_margin_m)]
    return rows


#: Hops along ``similar`` links after a walk the budget cut short.
LINK_HOPS = 3


def _follow_links(
    db: Database, q: F64, c_r: F64, cfg: SearchConfig, w: _Walk, box: bool, exclude: I64
) -> None:
    """Figure 6's shortcut: from the best leaf to its similar poses, while that improves."""
    for _ in range(LINK_HOPS):
        before = w.best.row
        links = _links(db, w.best, c_r, cfg, box, exclude)
        w.best = _evaluate(db, q, c_r, links, cfg, w.best)
        if w.best.row == before:
            return


def _walk(
    db: Database, q: F64, order: int, c_r: F64, cfg: SearchConfig, box: bool, exclude: I64
) -> _Walk:
    """Figure 5 with the exact group bound (module docstring); ``box``: apply the box rule;
    ``exclude``: clip indices left out (a group's bound holds for any subset of it).

    Groups go in batches (the first of ``min_candidates`` rows, then growing within the
    budget). When the budget or ``max_clusters`` ends the walk before the bound does, the
    best leaf's ``similar`` links are followed (they reach poses of other clusters that
    the walk did not get to) and the answer is marked not proven (``exact``).
    """
    ix = db.index
    w = _Walk(_Best())
    span = ix.order_rows(order)
    if span.stop - span.start <= cfg.min_candidates:
        # the first batch would hold every group: bounding them costs more than it saves
        rows = _allowed(db, np.arange(span.start, span.stop), exclude)
        w.seen = len(rows)
        if box:
            rows = rows[_in_box6(ix.box6[rows], c_r, cfg.box_margin_m)]
        w.pruned, w.evaluated = w.seen - len(rows), len(rows)
        w.best = _evaluate(db, q, c_r, rows, cfg, w.best)
        return w
    gids, lb = _group_bounds(db, q, order, c_r, cfg, box)
    sizes = np.cumsum(np.diff(ix.group_ptr)[gids])
    i, batch = 0, cfg.min_candidates
    while i < len(gids) and lb[i] < w.best.cost:
        if w.best.row >= 0 and (w.evaluated >= cfg.max_poses or i >= cfg.max_clusters):
            w.exact = False
            _follow_links(db, q, c_r, cfg, w, box, exclude)
            break
        done = sizes[i - 1] if i else 0
        j = max(i + 1, int(np.searchsorted(sizes, done + batch)))
        j = min(j, int(np.searchsorted(lb, w.best.cost)))  # all later bounds past the best
        rows = _allowed(db, _ranges(ix.group_ptr, gids[i:j]), exclude)
        w.seen += len(rows)
        if box:
            n = len(rows)
            rows = rows[_in_box6(ix.box6[rows], c_r, cfg.box_margin_m)]
            w.pruned += n - len(rows)
        w.best = _evaluate(db, q, c_r, rows, cfg, w.best)
        w.evaluated += len(rows)
        i = max(j, i + 1)
        # batches grow fourfold (fewer, larger numpy calls), but the next one should not
        # bring more eligible rows than the budget has left, at the share seen so far
        share = max(w.evaluated / max(w.seen, 1), 0.05)
        left = (cfg.max_poses - w.evaluated) / share
        batch = int(max(cfg.min_candidates, min(4 * batch, left)))
    return w


def clips_of(db: Database, order: str) -> I64:
    """The clip indices that serve ``order``, ascending."""
    return np.unique(db.pose_clip[db.order_poses[parse_order(order)]]).astype(np.int64)


def _excluded(db: Database, order: str, exclude: Collection[int]) -> I64:
    out = np.asarray(sorted(exclude), dtype=np.int64)
    if not len(out):  # the search's plain call: nothing to check
        return out
    if not len(np.setdiff1d(clips_of(db, order), out)):
        raise ValueError(f"every clip for {order} is excluded ({len(out)} clips)")
    return out


def search(
    db: Database, order: str, target_m: NDArray[np.floating], posture: NDArray[np.floating],
    character_height_m: float, config: SearchConfig = SearchConfig(),  # noqa: B008 - frozen
    exclude: Collection[int] = (),
) -> SearchResult:  # fmt: skip
    """The clustered search.

    Args:
        order: ``"kick-left"``, ``"kick-right"``, ``"punch-left"`` or ``"punch-right"``.
        target_m: ``(3,)`` target c in the fighter's root frame, metres.
        posture: ``(P, 3)`` current posture q_r (``features.posture`` of the character).
        character_height_m: size_c of eq. 1.
        exclude: clip indices not to choose (the next best clip: a fallback when the
            best one's adaptation would not be believable). ValueError if that leaves
            none for ``order``.
    """
    o = parse_order(order)
    q = _check(posture, db, o)
    c_r = scale_target(target_m, db.actor_height_m, character_height_m)
    skip = _excluded(db, order, exclude)
    with one_blas_thread:
        w = _walk(db, q, o, c_r, config, True, skip)
        # no budget cut applies before a first eligible pose: an empty walk is exact
        reachable = w.best.row >= 0
        if not reachable:
            w = _walk(db, q, o, c_r, config, False, skip)
        return _result(db, w.best, c_r, reachable, w.seen, w.pruned, w.exact)


def search_exhaustive(
    db: Database, order: str, target_m: NDArray[np.floating], posture: NDArray[np.floating],
    character_height_m: float, config: SearchConfig = SearchConfig(),  # noqa: B008 - frozen
    prune: bool = True, exclude: Collection[int] = (),
) -> SearchResult:  # fmt: skip
    """The reference: same cost and eligibility over every pose (``prune``: exact early
    stop; ``exclude`` as for ``search``)."""
    o = parse_order(order)
    q = _check(posture, db, o)
    c_r = scale_target(target_m, db.actor_height_m, character_height_m)
    ix = db.index
    span = _allowed(db, np.arange(ix.order_rows(o).start, ix.order_rows(o).stop),
                    _excluded(db, order, exclude))  # fmt: skip
    ok = span[_in_box6(ix.box6[span], c_r, config.box_margin_m)]
    reachable = bool(len(ok))
    with one_blas_thread:
        best = _evaluate(db, q, c_r, ok if reachable else span, config, _Best(), prune)
    n = len(span)
    return _result(db, best, c_r, reachable, n, n - len(ok))
