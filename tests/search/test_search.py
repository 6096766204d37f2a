"""The search on the built-in library: box rule, order filter, out of reach, file format."""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import numpy as np
import pytest

from sparring.bench import search as bench_search
from sparring.server.search import build, dbfile, query, sources
from sparring.server.search.clips import ORDERS
from sparring.server.search.database import Database

H = 1.80


@pytest.fixture(scope="module")
def lib() -> tuple[list, float]:
    return sources.from_library()


@pytest.fixture(scope="module")
def db(lib: tuple[list, float]) -> Database:
    return build.build(*lib)


def _queries(db: Database, n: int = 120) -> list[bench_search.Query]:
    return bench_search.make_queries(db, n, H, seed=1)


def test_clustered_never_ignores_the_box_rule_when_an_eligible_clip_exists(db: Database) -> None:
    for q in _queries(db):
        r = query.search(db, q.order, q.target_m, q.posture, H)
        c_r = query.scale_target(q.target_m, db.actor_height_m, H)
        exists = query.eligible(db, db.order_poses[ORDERS.index(q.order)], c_r).any()
        assert r.reachable == bool(exists)
        if exists:
            row = np.flatnonzero((db.pose_clip == r.clip_index) & (db.pose_frame == r.start_frame))
            assert query.eligible(db, row, c_r).all()


def test_order_filter(db: Database) -> None:
    for q in _queries(db, 40):
        for order in ORDERS:
            r = query.search(db, order, q.target_m, q.posture, H)
            info = db.clips[r.clip_index]
            assert f"{info.kind}-{info.side}" == order


def test_out_of_reach_still_answers(db: Database) -> None:
    posture = db.poses[0].astype(float)
    for fn in (query.search, query.search_exhaustive):
        r = fn(db, "punch-left", np.array([0.0, 1.4, 9.0]), posture, H)
        assert not r.reachable and r.clip.startswith("punch") and r.d_c > 7.0


def test_pruned_exhaustive_equals_brute_force(db: Database) -> None:
    for q in _queries(db, 30):
        a = query.search_exhaustive(db, q.order, q.target_m, q.posture, H)
        b = query.search_exhaustive(db, q.order, q.target_m, q.posture, H, prune=False)
        assert a.cost == pytest.approx(b.cost)


def test_a_perfect_match_costs_nothing(db: Database) -> None:
    row = int(db.order_poses[0][5])
    clip, k = (
        int(db.pose_clip[row]),
        int(db.pose_frame[row] - db.clip_first[int(db.pose_clip[row])]),
    )
    from sparring.server.search.features import in_root_frame

    c = in_root_frame(db.hit_path_m[clip, k : k + 1].astype(float), db.pose_root[row])[0]
    r = query.search_exhaustive(db, ORDERS[0], c, db.poses[row].astype(float), db.actor_height_m)
    assert r.cost == pytest.approx(0.0, abs=1e-3)


def test_database_file_round_trip(db: Database, tmp_path: Path) -> None:
    path = tmp_path / "lib.npz"
    dbfile.save(db, path)
    again = dbfile.load(path)
    assert again.clips == db.clips and again.actor_height_m == db.actor_height_m
    np.testing.assert_array_equal(again.poses, db.poses)
    q = _queries(db, 1)[0]
    a = query.search(db, q.order, q.target_m, q.posture, H)
    assert query.search(again, q.order, q.target_m, q.posture, H) == a


def test_corrupt_truncated_and_wrong_version_files(db: Database, tmp_path: Path) -> None:
    good = tmp_path / "good.npz"
    dbfile.save(db, good)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a database")
    cut = tmp_path / "cut.npz"
    cut.write_bytes(good.read_bytes()[:2000])
    old = tmp_path / "old.npz"
    dbfile.VERSION += 1
    try:
        dbfile.save(db, old)
    finally:
        dbfile.VERSION -= 1
    newer = f"version {dbfile.VERSION + 1}"
    for path, words in ((junk, "not a readable"), (cut, "not a readable"), (old, newer)):
        with pytest.raises(dbfile.DatabaseError, match=re.escape(str(path))) as e:
            dbfile.load(path)
        assert words in str(e.value)
    with zipfile.ZipFile(good) as z, zipfile.ZipFile(tmp_path / "part.npz", "w") as out:
        for item in z.namelist():
            if item != "similar.npy":
                out.writestr(item, z.read(item))
    with pytest.raises(dbfile.DatabaseError, match=r"part\.npz"):
        dbfile.load(tmp_path / "part.npz")


def test_bench_code_path_end_to_end(lib: tuple[list, float]) -> None:
    s = bench_search.Settings(factors=(1, 2), queries=8, exhaustive_queries=8)
    result = bench_search.run(*lib, s)
    assert set(result["sizes"]) == {"1x", "2x"}
    for r in result["sizes"].values():
        assert {"clustered", "exhaustive", "speedup_p50", "within_5pc", "build_s"} <= set(r)
        assert 0.0 <= r["within_5pc"] <= 1.0 and r["clustered"]["runs"] == 8
    assert "paper" in bench_search.table(result)
