"""`sparring bench follow` end to end on a short session, and its pieces on hand-made input."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sparring.bench import following
from sparring.server.motion import characters
from sparring.server.motion.motion import Motion
from tests.conftest import MOCAP


@pytest.fixture(scope="module")
def result(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    out = tmp_path_factory.mktemp("follow")
    s = following.Settings(seconds=6.0, characters=("kid", "giant"),
                           databases=("builtin", "accad-male2"))  # fmt: skip
    return following.run(s, MOCAP, out), out


def test_one_row_per_database_and_character_with_every_figure(result: tuple[dict, Path]) -> None:
    r, out = result
    assert [(w["database"], w["user"], w["character"]) for w in r["rows"]] == [
        ("builtin", "synthetic", "kid"), ("builtin", "synthetic", "giant"),
        ("builtin", "backing", "kid"), ("builtin", "backing", "giant"),
        ("accad-male2", "synthetic", "kid"), ("accad-male2", "synthetic", "giant"),
    ]  # the recorded user on the built-in library only  # fmt: skip
    for w in r["rows"]:
        assert 0.0 <= w["in_band"] <= 1.0 and 0.0 <= w["facing"] <= 1.0
        assert w["contacts"] > 0 and w["peak_joint_m_s"] > 0.5  # it moved, and stood
        assert w["skating_worst_m"] >= w["skating_p99_m"] >= 0.0
    text = following.table(r)
    assert text.count("\n") == len(r["rows"]) + 1 and "accad-male2  synthetic giant" in text
    for png in r["pngs"].values():
        assert (out / png).read_bytes().startswith(b"\x89PNG")


def test_the_recorded_user_backs_off_a_metre_and_comes_back_without_a_jump() -> None:
    head = following.backing(MOCAP)
    t = np.arange(0.0, 40.0, following.DT_S)
    pos = np.array([head(x) for x in t])
    start = pos[0]
    away = np.hypot(*(pos - start)[:, [0, 2]].T)
    assert away.max() > 1.0  # it backs off over a metre
    back = np.flatnonzero((away[1:] < 0.05) & (away[:-1] >= 0.05))
    assert len(back) >= 2  # and comes back, again and again
    steps = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    assert steps.max() < 0.03  # 1.8 m/s at most: a person walking, stitched without a jump
    assert pos[:, 1].min() > 1.3 and pos[:, 1].max() < 1.7  # a head, bobbing


def _still_session(yaw: np.ndarray) -> following.Session:
    skel = characters.library()["master"].skeleton
    n = yaw.size
    lrot = np.tile([0.0, 0.0, 0.0, 1.0], (n, skel.n_joints, 1))
    motion = Motion.from_root(skel, np.tile([0.0, 0.9, 0.0], (n, 1)), lrot, following.DT_S)
    zero = np.zeros(n)
    return following.Session(motion, np.ones((n, 2), bool), zero, zero, np.zeros((n, 3)), yaw)


def test_the_fastest_turn_is_the_second_that_turned_most() -> None:
    n = round(10.0 / following.DT_S)
    yaw = np.zeros(n)
    k = round(6.0 / following.DT_S)
    yaw[k:] = np.linspace(0.0, np.pi, n - k).clip(max=1.0)  # a turn of 1 rad starting at 6 s
    s = _still_session(yaw)
    at = following.fastest_turn(s)
    assert 6.0 - 1.0 <= at * following.DT_S <= 6.0 + 0.1
    off = np.zeros(n)
    off[k : k + 30] = np.nan  # a strike during that turn: the second after it instead
    s = following.Session(s.motion, s.planted, off, s.away_m, s.head_m, s.yaw_rad)
    assert following.fastest_turn(s) * following.DT_S >= 6.5 - 1e-9


def test_shares_count_only_the_time_not_striking_after_the_approach() -> None:
    n = round(5.0 / following.DT_S)
    s = _still_session(np.zeros(n))
    near, far = (x for x in following.locomotion.band_m(1.75))
    away = np.full(n, 0.5 * (near + far))
    away[: round(3.0 / following.DT_S)] = 9.0  # the approach: not counted
    away[-30:] = far + 0.1  # out of the band
    away[-60:-30] = np.nan  # striking
    s = following.Session(s.motion, s.planted, np.zeros(n), away, s.head_m, s.yaw_rad)
    band, facing = following.shares(s, 1.75)
    counted = n - round(3.0 / following.DT_S) - 30
    assert band == pytest.approx((counted - 30) / counted) and facing == 1.0


def test_the_cli_prints_the_table(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "sparring.server.cli", "bench", "follow", "--seconds", "4",
         "--character", "master", "--db", "builtin", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "builtin      synthetic master" in done.stdout and "backing   master" in done.stdout
    assert "targets (issue 12)" in done.stdout
    assert (tmp_path / "following_turn.png").exists()
