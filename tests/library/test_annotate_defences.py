"""Defences found in real captures (issue 13): blocks, the dodge and the ducks of ACCAD
Male2 are labelled from their motion; no strike, step, guard or stance move is one.

The file names are the ground truth here only: ``Block<arm><level>`` (arm Left, Right or
Middle for both arms; level High covers the head, Middle and Low the trunk),
``Dodge<side>`` a slip, ``Duck<side>`` a duck (no side: the head goes down).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from sparring.server.library import annotate, defences
from sparring.server.motion import bvh, joint_map, kinematics, mirror, units
from sparring.server.motion.motion import Motion
from sparring.server.search import dbfile, query
from sparring.server.search.clips import ORDERS
from tests.conftest import MOCAP
from tests.library.test_annotate import DT_S, master_clip
from tests.server.serve_process import environment

FOLDERS = ("accad-male2", "accad-male2-more", "bandai-namco-1")
FILES = sorted(p for f in FOLDERS for p in (MOCAP / f).glob("*.bvh"))
DEFENCE_KEYS = ("type", "defence", "zone", "side", "block_joint")


def expected(stem: str) -> tuple[str, str, str | None, str | None] | None:
    """(defence, zone, side, block joint) the file name gives, None for a non-defence."""
    if m := re.search(r"Block(Left|Right|Middle)(High|Middle|Low)", stem):
        arm, level = m.groups()
        side = None if arm == "Middle" else arm.lower()
        return "block", "head" if level == "High" else "trunk", side, side and f"{arm}Hand"
    if m := re.search(r"Dodge(Left|Right)", stem):
        return "slip", "head", m.group(1).lower(), None
    return ("duck", "head", None, None) if "Duck" in stem else None


DEFENCES = [p for p in FILES if expected(p.stem)]
BLOCKS = [p for p in DEFENCES if "Block" in p.stem]


@cache
def motion(path: Path) -> Motion:
    return bvh.read(path, scale=units.guess_scale_file(path))


@cache
def annotated(path: Path) -> annotate.Annotation:
    return annotate.annotate(motion(path))


# --- the rules on hand-made clips -------------------------------------------------------


def hold(frames: int, at: int, ramp: int, length: int) -> np.ndarray:
    """``(frames,)`` 0 -> 1 linearly over ``ramp`` frames from ``at``, 1 for ``length``, back."""
    t = np.arange(frames, dtype=np.float64)
    up = np.clip((t - at) / ramp, 0.0, 1.0)
    return np.minimum(up, np.clip((at + ramp + length + ramp - t) / ramp, 0.0, 1.0))


def test_valley_held_and_arrival_by_hand() -> None:
    assert defences.valley(np.array([0.0, -0.1, -0.3, -0.1, 0.1])) == pytest.approx((0.3, 2))
    assert defences.valley(np.array([0.0, -0.1, -0.2, -0.2]))[0] == 0.0  # settling: no dip
    shift = 0.4 * hold(40, 10, 4, 10)  # in place from frame 14 to 24
    assert defences.held(shift, 8) == pytest.approx((0.4, 14))
    path = np.stack([shift, 0 * shift, 0 * shift], axis=1)
    assert defences.arrival(path, 14, 8) == 14  # 0.3 at frame 13 is 0.1 away


def test_a_raised_and_held_fist_is_a_high_block() -> None:
    p, jm, h = master_clip(60)
    p[:, jm["fist_left"], 1] += 0.5 * hold(60, 20, 4, 15)  # up 0.5 m in 4 frames, held 0.5 s
    a = annotate.annotate_positions(p, DT_S, jm, h)
    assert (a.type, a.defence, a.zone, a.side, a.block_joint) == (
        "defence", "block", "head", "left", "LeftFist",
    )  # fmt: skip
    assert a.cover_frame == 24  # where it arrives (0.125 m short a frame before)
    p[:, jm["fist_right"], 1] += 0.4 * hold(60, 20, 4, 15)  # both arms: no side, no arm
    a = annotate.annotate_positions(p, DT_S, jm, h)
    assert (a.defence, a.zone, a.side, a.block_joint) == ("block", "head", None, None)


def test_a_dropped_fist_blocks_the_trunk_and_a_thrust_one_is_a_punch() -> None:
    p, jm, h = master_clip(60)
    low = p.copy()
    low[:, jm["fist_right"], 1] -= 0.4 * hold(60, 20, 4, 15)
    a = annotate.annotate_positions(low, DT_S, jm, h)
    assert (a.defence, a.zone, a.side, a.block_joint) == ("block", "trunk", "right", "RightFist")
    p[:, jm["fist_right"], 2] += 0.6 * hold(60, 20, 4, 15)  # held far out in front: no block
    assert annotate.annotate_positions(p, DT_S, jm, h).type == "punch"


def test_a_head_moved_over_planted_feet_slips_and_a_lowered_body_ducks() -> None:
    p, jm, h = master_clip(60)
    slip = p.copy()
    slip[:, jm.indices(["neck", "head"]), 0] -= 0.25 * hold(60, 20, 5, 10)[:, None]
    a = annotate.annotate_positions(slip, DT_S, jm, h)
    assert (a.type, a.defence, a.zone, a.side, a.cover_frame) == (
        "defence", "slip", "head", "right", 25,
    )  # fmt: skip
    knee = p[0, jm["knee_left"], 1]
    upper = p[0, :, 1] > knee + 0.05  # everything above the knees goes down 0.3 m
    p[:, upper, 1] -= 0.3 * hold(60, 20, 5, 10)[:, None]
    a = annotate.annotate_positions(p, DT_S, jm, h)
    assert (a.type, a.defence, a.zone, a.side, a.block_joint) == (
        "defence", "duck", "head", None, None,
    )  # fmt: skip
    assert 25 <= (a.cover_frame or 0) <= 35


# --- real takes ------------------------------------------------------------------------


def test_the_folders_hold_the_defences_of_the_issue() -> None:
    blocks = {p.stem.removeprefix("Male2_") for p in BLOCKS}
    assert blocks == {
        "E11_BlockLeftHigh", "E13_BlockRightHigh", "E12_BlockLeftLow", "E14_BlockRightLow",
        "E15_BlockLeftMiddle", "E16_BlockRightMiddle", "E17_BlockMiddleHigh",
        "E18_BlockMiddleLow",
    }  # fmt: skip
    assert len(DEFENCES) == 11 and len(FILES) == 47


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_defences_and_only_they_are_labelled_defences(path: Path) -> None:
    a = annotated(path)
    want = expected(path.stem)
    if want is None:
        assert a.type != "defence" and a.defence is None and a.cover_frame is None
        return
    assert tuple(getattr(a, k) for k in DEFENCE_KEYS) == ("defence", *want)
    assert a.strike_joint is None and a.contact_frame is None
    assert a.cover_frame is not None and 0 < a.cover_frame < motion(path).n_frames - 1


@pytest.mark.parametrize(
    ("take", "kind"),
    [("E1_TurnAroundRight", "guard"), ("E2_TurnAroundLeft", "guard"),
     ("E4_QuickAdvance", "step"), ("E6_QuickRetreat", "step"),
     ("E7_SuperFastAdvance", "step")],
)  # fmt: skip
def test_stance_moves_stay_stance_moves(take: str, kind: str) -> None:
    assert annotated(MOCAP / "accad-male2-more" / f"Male2_{take}.bvh").type == kind


def _held_place(rel: np.ndarray, dt_s: float) -> tuple[np.ndarray, int]:
    """An independent reading of a block's hold: the longest run of frames in which the
    fist (``rel``: ``(F, 3)`` metres from the chest) is 20 cm or more from where it starts
    and slower than 0.5 m/s; its mean place and its first frame."""
    speed = np.linalg.norm(np.gradient(rel, dt_s, axis=0), axis=1)
    held = (np.linalg.norm(rel - rel[0], axis=1) >= 0.2) & (speed < 0.5)
    runs = np.flatnonzero(np.diff(np.r_[0, held.astype(int), 0])).reshape(-1, 2)
    start, stop = max(runs, key=lambda r: r[1] - r[0])
    return rel[start:stop].mean(axis=0), int(start)


@pytest.mark.parametrize("path", BLOCKS, ids=lambda p: p.stem)
def test_a_blocks_cover_frame_is_where_its_fist_reaches_the_held_place(path: Path) -> None:
    """The cover frame is the first at which the blocking fist is at the place it is held
    at (within 8 cm, give or take 3 frames), and no later than the hold; for a two-arm
    block, both fists."""
    m, a = motion(path), annotated(path)
    jm = joint_map.detect(m.skeleton)
    p = kinematics.positions(m)
    assert a.cover_frame is not None
    for side in [a.side] if a.side else ["left", "right"]:
        rel = p[:, jm[f"fist_{side}"]] - p[:, jm["chest"]]
        place, hold_start = _held_place(rel, m.frame_time_s)
        near = np.linalg.norm(rel - place, axis=1)
        arrives = int(np.flatnonzero(near <= 0.08)[0])
        assert near[a.cover_frame] <= 0.1, side
        assert abs(a.cover_frame - arrives) <= 3 and a.cover_frame <= hold_start, side


def test_evasion_cover_frames_are_the_farthest_and_the_lowest_head() -> None:
    for path in DEFENCES:
        a, m = annotated(path), motion(path)
        if a.defence == "block":
            continue
        jm = joint_map.detect(m.skeleton)
        head = kinematics.positions(m)[:, jm["head"]]
        assert a.cover_frame is not None
        if a.defence == "duck":
            assert abs(a.cover_frame - int(np.argmin(head[:, 1]))) <= 2, path.stem
        else:
            away = np.linalg.norm((head - head[0])[:, [0, 2]], axis=1)
            assert abs(a.cover_frame - int(np.argmax(away))) <= 2, path.stem


ONE_SIDED = [p for p in DEFENCES if (want := expected(p.stem)) and want[2]]


@pytest.mark.parametrize("path", ONE_SIDED, ids=lambda p: p.stem)
def test_a_mirrored_defence_is_the_other_sides(path: Path) -> None:
    m = motion(path)
    ann = annotated(path).to_dict()
    seen = annotate.annotate(mirror.mirror(m, mirror.Plane(-0.7, (0.3, -0.1)))).to_dict()
    swapped = annotate.mirrored(ann, mirror.partner_names(m.skeleton))
    keys = (*DEFENCE_KEYS, "cover_frame")
    assert {k: swapped[k] for k in keys} == {k: seen[k] for k in keys}
    assert swapped["side"] != ann["side"] and swapped["cover_frame"] == ann["cover_frame"]
    if ann["block_joint"]:
        assert swapped["block_joint"] == ann["block_joint"].replace(
            ann["side"].capitalize(), swapped["side"].capitalize()
        )


def test_annotation_refuses_a_half_defence() -> None:
    base = ("defence", None, None, None, None, 1.8, None, 0.5)
    with pytest.raises(ValueError, match="defence None"):
        annotate.Annotation(*base)
    with pytest.raises(ValueError, match="head or the trunk"):
        annotate.Annotation(*base, defence="duck", zone="legs")
    with pytest.raises(ValueError, match="defence 'block'"):
        annotate.Annotation("guard", *base[1:], defence="block", zone="head")


# --- databases ------------------------------------------------------------------------

STRIKES = ("E1_JabLeft", "E4_CrossRight", "G8_RoundhouseLeft", "G9_RoundhouseRight")


def sparring(*args: str) -> subprocess.CompletedProcess[str]:
    """``sparring ARGS`` as a subprocess of this checkout's code."""
    return subprocess.run(
        [sys.executable, "-m", "sparring.server.cli", *args],
        capture_output=True, text=True, timeout=240, env=environment(),
    )  # fmt: skip


@pytest.fixture(scope="module")
def db_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A database of four strikes and every defence file, mirrored, from a folder of links."""
    root = tmp_path_factory.mktemp("defences")
    folder = root / "motions"
    folder.mkdir()
    for path in [*DEFENCES, *(MOCAP / "accad-male2" / f"Male2_{t}.bvh" for t in STRIKES)]:
        os.symlink(path, folder / path.name)
    out = root / "db.npz"
    done = sparring("db", "build", str(folder), "--mirror", "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["kinds"]["defence"] == 11 + 7  # and a copy of each one-sided one
    return out


def test_db_info_lists_each_defence_with_its_fields(db_path: Path) -> None:
    done = sparring("db", "info", "--db", str(db_path), "--json")
    assert done.returncode == 0, done.stderr
    clips = {c["name"]: c for c in json.loads(done.stdout)["clips"]}
    for path in DEFENCES:
        a, entry = annotated(path), clips[path.stem]
        assert {k: entry[k] for k in DEFENCE_KEYS} == {k: getattr(a, k) for k in DEFENCE_KEYS}
        assert entry["cover_frame"] == a.cover_frame and entry["frames"] == motion(path).n_frames
        assert entry["strike_joint"] is None and entry["contact_frame"] is None
        if a.side:
            copy = clips[path.stem + "~mirror"]
            assert copy["side"] != a.side and copy["cover_frame"] == a.cover_frame
            assert (copy["block_joint"] is None) == (a.block_joint is None)
    text = sparring("db", "info", "--db", str(db_path)).stdout
    assert re.search(r"Male2_E17_BlockMiddleHigh +defence +- +77 frames .* block head cover", text)


def test_no_order_is_ever_served_a_defence(db_path: Path) -> None:
    db = dbfile.load(db_path)
    defences = [i for i, c in enumerate(db.clips) if c.kind == "defence"]
    assert len(defences) == 18 and all(db.clip_order[i] == -1 for i in defences)
    assert not set(db.pose_clip.tolist()) & set(defences)  # no leaf, no link into one
    posture = db.poses[0].astype(np.float64)
    rng = np.random.default_rng(13)
    for order in ORDERS:
        for target in rng.uniform([-0.6, 0.3, 0.2], [0.6, 1.9, 1.2], (6, 3)):
            for find in (query.search, query.search_exhaustive):
                info = db.clips[find(db, order, target, posture, 1.8).clip_index]
                assert f"{info.kind}-{info.side}" == order, (order, target, info.name)


def test_one_database_from_the_strike_and_the_defence_folders(tmp_path: Path) -> None:
    strikes = tmp_path / "strikes"
    strikes.mkdir()
    for take in STRIKES:
        os.symlink(MOCAP / "accad-male2" / f"Male2_{take}.bvh", strikes / f"Male2_{take}.bvh")
    more = MOCAP / "accad-male2-more"
    alone = sparring("db", "build", str(more), "--out", str(tmp_path / "more.npz"))
    assert alone.returncode == 2 and "none of the 14 clips is an annotated kick or punch" in (
        alone.stderr
    )
    out = tmp_path / "both.npz"
    done = sparring("db", "build", str(strikes), str(more), "--out", str(out))
    assert done.returncode == 0, done.stderr
    kinds = [c.kind for c in dbfile.load(out).clips]
    assert len(kinds) == 18 and kinds.count("defence") == 9  # the 9 defences of the issue
