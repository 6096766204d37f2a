"""The clustered walk's bounds, its exactness without a budget, the posture features
from the adaptation representation, and the root frame convention."""

from __future__ import annotations

import numpy as np
import pytest

from sparring.bench import search as bench_search
from sparring.bench import search_synth
from sparring.server.library import catalog
from sparring.server.motion import characters, kinematics, quat
from sparring.server.motion.motion import Motion
from sparring.server.search import build, features, query, sources
from sparring.server.search.clips import ORDERS
from sparring.server.search.commands import pose_posture
from sparring.server.search.database import Database
from sparring.server.search.result import SearchConfig
from sparring.server.search.threads import _controller, one_blas_thread

H = 1.80
#: A tiny first batch forces the walk through many groups even on a small library.
WALK = SearchConfig(min_candidates=16, max_poses=10**9)


@pytest.fixture(scope="module")
def lib() -> tuple[list, float]:
    return sources.from_library()


@pytest.fixture(scope="module")
def db3(lib: tuple[list, float]) -> Database:
    clips, height = lib
    return build.build(search_synth.library(clips, 3, seed=2), height, build.BuildConfig(12))


def test_group_bounds_never_exceed_a_cost_in_their_group(db3: Database) -> None:
    ix, h = db3.index, db3.actor_height_m
    for q in bench_search.make_queries(db3, 24, H, seed=5):
        c_r = query.scale_target(q.target_m, h, H)
        gids, lb = query._group_bounds(db3, q.posture, ORDERS.index(q.order), c_r, WALK, False)
        for g, bound in zip(gids, lb, strict=True):
            rows = np.arange(ix.group_ptr[g], ix.group_ptr[g + 1])
            al = ix.bank.align(q.posture, rows)
            local = query._local_target(db3, c_r, al)
            d2 = query._path_distance(db3, ix.clip[rows], ix.offset[rows], ix.root[rows], local)
            cost = np.sqrt(al.cost) * h + query._nearest(db3, ix.clip[rows], d2)[0]
            assert bound <= cost.min() + 1e-6
        assert np.all(np.diff(lb) >= 0)  # suffix minima: the walk may stop at the first


def test_unbudgeted_walk_is_exact_and_proven(db3: Database) -> None:
    for q in bench_search.make_queries(db3, 60, H, seed=6):
        c = query.search(db3, q.order, q.target_m, q.posture, H, WALK)
        e = query.search_exhaustive(db3, q.order, q.target_m, q.posture, H)
        assert c.reachable == e.reachable and c.proven
        assert c.cost == pytest.approx(e.cost, rel=1e-4, abs=1e-6)


def test_an_excluded_clip_is_never_chosen_and_the_walk_stays_exact(db3: Database) -> None:
    """The fallback's search (``exclude``): the best of the other clips, as the
    exhaustive reference finds it with the same clips left out."""
    for q in bench_search.make_queries(db3, 30, H, seed=8):
        first = query.search(db3, q.order, q.target_m, q.posture, H, WALK)
        skip = {first.clip_index}
        c = query.search(db3, q.order, q.target_m, q.posture, H, WALK, exclude=skip)
        e = query.search_exhaustive(db3, q.order, q.target_m, q.posture, H, exclude=skip)
        assert c.clip_index != first.clip_index and c.clip_index == e.clip_index
        assert c.cost == pytest.approx(e.cost, rel=1e-4, abs=1e-6) and c.proven
        if c.reachable == first.reachable:  # else the box rule no longer narrows the field
            assert c.cost >= first.cost - 1e-9


def test_excluding_every_clip_of_an_order_is_one_clear_error(db3: Database) -> None:
    q = bench_search.make_queries(db3, 1, H, seed=9)[0]
    every = set(query.clips_of(db3, q.order).tolist())
    others = set(range(len(db3.clips))) - every
    r = query.search(db3, q.order, q.target_m, q.posture, H, exclude=others)  # other orders'
    assert r.clip_index in every
    for fn in (query.search, query.search_exhaustive):
        with pytest.raises(ValueError, match=f"every clip for {q.order} is excluded"):
            fn(db3, q.order, q.target_m, q.posture, H, exclude=every)


def test_a_cut_walk_says_so(db3: Database) -> None:
    cut = SearchConfig(min_candidates=16, max_poses=16)
    results = [
        query.search(db3, q.order, q.target_m, q.posture, H, cut)
        for q in bench_search.make_queries(db3, 20, H, seed=7)
    ]
    assert not all(r.proven for r in results)
    assert all(r.candidates < db3.n_poses for r in results)


def _blas_threads() -> list[int]:
    return [i["num_threads"] for i in _controller().info() if i["user_api"] == "blas"]


def test_blas_limit_is_restored_after_nested_queries() -> None:
    before = _blas_threads()
    with one_blas_thread:
        with one_blas_thread:
            assert set(_blas_threads()) == {1}
        assert set(_blas_threads()) == {1}
    assert _blas_threads() == before


def test_the_actor_s_own_pose_draws_as_its_joints_over_its_height() -> None:
    m = catalog.load_motion("kick-high-left")
    gpos = kinematics.positions(m)
    roles = features.role_joints(m.skeleton)
    idx = [m.skeleton.index(roles[r]) for r in features.FEATURE_ROLES]
    np.testing.assert_allclose(features.humanoid_cloud(m), gpos[:, idx] / 1.75, atol=1e-9)


def _annotation(clip: str) -> tuple[int, str]:
    """A built-in strike's contact frame and striking joint."""
    info = next(i for i in catalog.load_catalog() if i.name == clip)
    assert info.contact_frame is not None and info.strike_joint
    return info.contact_frame, info.strike_joint


def _pose(char: characters.Character, clip: str, frame: int) -> tuple[np.ndarray, np.ndarray]:
    """Local rotations and translations of a built-in frame on ``char`` (as pose_posture)."""
    m = catalog.load_motion(clip)
    lpos = char.skeleton.offsets_m.copy()
    lpos[0] = m.lpos_m[frame, 0] * (char.skeleton.offsets_m[0, 1] / m.skeleton.offsets_m[0, 1])
    return m.lrot[frame], lpos


def _postures(char: characters.Character, frame: int) -> tuple[np.ndarray, np.ndarray]:
    """(q_r, the replaced stand-in: role joints over the height) of a kick frame, about
    the hips (the root height is the guard's own, not a proportion)."""
    lrot, lpos = _pose(char, "kick-high-left", frame)
    skel = char.skeleton
    gpos = kinematics.forward(skel, lrot, lpos)[1]
    roles = features.role_joints(skel)
    old = gpos[[skel.index(roles[r]) for r in features.FEATURE_ROLES]] / char.height_m
    rep = features.posture(skel, lrot, lpos, char.height_m)
    return rep - rep[:1], old - old[:1]


def test_posture_is_morphology_independent() -> None:
    lib = characters.library()
    contact = _annotation("kick-high-left")[0]
    (rep_l, old_l), (rep_s, old_s) = (_postures(lib[n], contact) for n in ("longlegs", "stocky"))
    # the same local rotations on long and short legs: nearly the same posture, where
    # dividing positions by the height left centimetres of difference
    rep, old = np.abs(rep_l - rep_s).max(), np.abs(old_l - old_s).max()
    assert rep < 0.01 < old and rep < old / 4
    guard = _postures(lib["longlegs"], 0)[0]
    assert np.abs(rep_l - guard).max() > 0.1  # a different pose is not the same posture


def test_posture_stays_in_the_given_root_frame() -> None:
    char = characters.library()["master"]
    m = catalog.load_motion("guard")
    lpos = char.skeleton.offsets_m.copy()
    lpos[0] = m.lpos_m[0, 0]
    turn = quat.yaw_rotation(np.float64(0.5))
    turned_rot = m.lrot[0].copy()
    turned_rot[0] = quat.mul(turn, turned_rot[0])
    a = features.posture(char.skeleton, m.lrot[0], lpos, char.height_m)
    b = features.posture(char.skeleton, turned_rot, lpos, char.height_m)
    expected = quat.apply(np.broadcast_to(turn, (len(a), 4)), a)
    np.testing.assert_allclose(b, expected, atol=1e-9)  # turned with the fighter, not re-rooted


def test_built_in_clips_face_authored_plus_z(lib: tuple[list, float]) -> None:
    clips, _ = lib
    assert all(np.all(c.roots[:, 0] == 0.0) for c in clips)


def test_estimated_facing_agrees_with_the_authored_one_and_turns_with_the_clip() -> None:
    m = catalog.load_motion("punch-middle-right")
    contact, joint = _annotation("punch-middle-right")
    roles = features.role_joints(m.skeleton)

    def facing(motion: Motion) -> float:
        g = kinematics.positions(motion)
        return features.estimate_facing(g, m.skeleton, roles, joint, max(0, contact - 30), contact)

    assert abs(facing(m)) < np.radians(5.0)
    turned = m.lrot.copy()
    turned[:, 0] = quat.mul(quat.yaw_rotation(np.float64(1.2)), turned[:, 0])
    lpos = m.lpos_m.copy()
    lpos[:, 0] = quat.apply(quat.yaw_rotation(np.float64(1.2)), lpos[:, 0])
    assert facing(Motion(m.skeleton, turned, lpos, m.frame_time_s)) == pytest.approx(
        facing(m) + 1.2, abs=1e-9
    )


def test_a_target_straight_ahead_of_the_guard_needs_no_turn(lib: tuple[list, float]) -> None:
    db = build.build(*lib)
    char = characters.library()["master"]
    posture = pose_posture(char, "guard")
    for order, target in (("punch-right", (0.0, 1.45, 0.55)), ("kick-left", (0.0, 1.0, 0.8))):
        r = query.search(db, order, np.array(target), posture, char.height_m)
        assert r.reachable and abs(r.align_yaw_rad) < np.radians(10.0)
