"""Self-contained database files: the clips travel inside, a changed source is refused."""

from __future__ import annotations

import hashlib
import io
import json
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from sparring.server import config
from sparring.server.adapt import offline
from sparring.server.behaviour.planning import PlanningWorker
from sparring.server.behaviour.strike import PlanRequest
from sparring.server.cli import main
from sparring.server.motion import characters
from sparring.server.search import build, dbfile, sources
from tests.conftest import MOCAP

CLIPS = (
    "Male2_A1_Stand",
    "Male2_E1_JabLeft",
    "Male2_G8_RoundhouseLeft",
    "Male2_G9_RoundhouseRight",
)
TARGET = "0.2,1.0,0.7"  # in front of the fighter at the origin, chest high: a roundhouse reaches


def sparring(*args: str) -> subprocess.CompletedProcess[str]:
    """``sparring ARGS`` in a process of its own, stdout and stderr piped."""
    cmd = [sys.executable, "-m", "sparring.server.cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)


def _copy_clips(folder: Path) -> Path:
    folder.mkdir()
    for name in CLIPS:
        shutil.copy(MOCAP / "accad-male2" / f"{name}.bvh", folder)
    return folder


@pytest.fixture(scope="module")
def built(
    tmp_path_factory: pytest.TempPathFactory,
) -> tuple[Path, subprocess.CompletedProcess[str]]:
    """A database built by ``sparring db build`` from a folder that is then deleted."""
    root = tmp_path_factory.mktemp("selfcontained")
    folder = _copy_clips(root / "motions")
    out = root / "accad4.npz"
    done = sparring("db", "build", str(folder), "--out", str(out))
    shutil.rmtree(folder)
    return out, done


def _strike_args(db: Path, *extra: str) -> list[str]:
    out = db.parent / "strike.bvh"
    return [
        "strike", "--db", str(db), "--order", "kick-right", "--target", TARGET, "--out", str(out),
        "--json", *extra,
    ]  # fmt: skip


def _strike(db: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return sparring(*_strike_args(db, *extra))


def _strike_here(db: Path, *extra: str, capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """The same command in this process (the refusals need no process of their own)."""
    capsys.readouterr()
    code = main(_strike_args(db, *extra))
    out, err = capsys.readouterr()
    return code, out, err


def test_a_strike_from_a_database_whose_folder_is_gone_hits_its_target(built) -> None:
    db, done = built
    assert done.returncode == 0, done.stderr
    strike = _strike(db)
    assert strike.returncode == 0, strike.stderr
    report = json.loads(strike.stdout)
    assert report["clip"] == "Male2_G9_RoundhouseRight" and report["reachable"]
    assert report["error_m"] < 0.01
    assert (db.parent / "strike.bvh").stat().st_size > 1000


def _one_error_line(done: tuple[int, str, str]) -> str:
    code, out, err = done
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sparring: error: "), err
    return lines[0]


def test_the_same_folder_given_with_motions_is_accepted(built, tmp_path: Path, capsys) -> None:
    folder = _copy_clips(tmp_path / "again")
    code, out, err = _strike_here(built[0], "--motions", str(folder), capsys=capsys)
    assert code == 0, err
    assert json.loads(out)["error_m"] < 0.01


def test_a_changed_source_given_with_motions_is_refused_naming_it(
    built, tmp_path: Path, capsys
) -> None:
    folder = _copy_clips(tmp_path / "changed")
    jab = folder / "Male2_E1_JabLeft.bvh"
    jab.write_text(jab.read_text(encoding="utf-8").replace("0.", "1.", 1), encoding="utf-8")
    line = _one_error_line(_strike_here(built[0], "--motions", str(folder), capsys=capsys))
    assert str(jab) in line and "changed since the database was built" in line
    assert str(built[0]) in line and "sha256" in line


def test_a_missing_source_given_with_motions_is_refused_naming_it(
    built, tmp_path: Path, capsys
) -> None:
    folder = _copy_clips(tmp_path / "moved")
    (folder / "Male2_G8_RoundhouseLeft.bvh").unlink()
    (folder / "Male2_A1_Stand.bvh").rename(folder / "Stand.bvh")
    line = _one_error_line(_strike_here(built[0], "--motions", str(folder), capsys=capsys))
    assert str(folder / "Male2_A1_Stand.bvh") in line and "missing" in line
    assert "(and 1 more)" in line


def test_an_old_version_file_asks_for_a_rebuild(built, tmp_path: Path, capsys) -> None:
    old = tmp_path / "v2.npz"
    with zipfile.ZipFile(built[0]) as z, zipfile.ZipFile(old, "w") as w:
        for name in z.namelist():
            data = z.read(name)
            if name == "header.npy":
                with np.load(built[0]) as npz:
                    doc = json.loads(bytes(npz["header"]).decode())
                doc["version"] = 2
                buf = io.BytesIO()
                np.save(buf, np.frombuffer(json.dumps(doc).encode(), np.uint8))
                data = buf.getvalue()
            w.writestr(name, data)
    line = _one_error_line(_strike_here(old, capsys=capsys))
    assert (
        str(old) in line and "version 2" in line and "rebuild it with `sparring db build`" in line
    )


def test_the_file_holds_every_clip_it_was_built_from(built) -> None:
    loaded = dbfile.load_with_clips(built[0])
    assert sorted(loaded.motions) == sorted(CLIPS) == sorted(c.name for c in loaded.db.clips)
    for name in CLIPS:
        again = offline.clip_of(loaded.motions[name])
        from_disk = offline.load_clip(name, str(MOCAP / "accad-male2"))
        np.testing.assert_array_equal(again.gpos_m, from_disk.gpos_m)


def test_a_file_saved_without_its_clips_needs_their_folder(tmp_path: Path) -> None:
    folder = _copy_clips(tmp_path / "motions")
    path = tmp_path / "bare.npz"
    dbfile.save(build.build(*sources.from_folder(folder)), path)
    with pytest.raises(dbfile.DatabaseError, match=r"holds no clips.*--motions"):
        dbfile.load_with_clips(path)
    assert sorted(dbfile.load_with_clips(path, folder).motions) == sorted(CLIPS)
    (folder / "Male2_E1_JabLeft.bvh").unlink()
    with pytest.raises(dbfile.DatabaseError, match=r"Male2_E1_JabLeft\.bvh: missing"):
        dbfile.load_with_clips(path, folder)


def test_the_planning_process_plans_from_the_file_alone(built) -> None:
    cfg = config.load(None, {"record_dir": "", "database": str(built[0])}, environ={})
    assert cfg.planning == "process" and cfg.motions_dir is None
    char = characters.library()[characters.DEFAULT_CHARACTER]
    lrot, root, _ = offline.guard_on(char, 1)
    worker = PlanningWorker(cfg)
    try:
        target = np.array([0.2, 1.0, 0.7])
        job = PlanRequest("plan", char, "kick-right", target, (root[0], lrot[0]))
        plan = worker.submit(job).result(timeout=120)
    finally:
        worker.shutdown()
    assert plan.clip == "Male2_G9_RoundhouseRight" and plan.reachable
    assert plan.predicted_error_m < 0.01


# -- crafted sources: each one DatabaseError naming the file ---------------------------------


def _npy(arr: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr)
    return buf.getvalue()


def _crafted(good: Path, out: Path, edit: Callable[[dict, dict], None]) -> Path:
    """``good`` with its header's ``sources`` and its source arrays changed by ``edit``."""
    with np.load(good) as z:
        doc = json.loads(bytes(z["header"]).decode())
        arrays = {"source_bytes": z["source_bytes"].copy(), "source_ptr": z["source_ptr"].copy()}
    edit(doc, arrays)
    members = {"header": np.frombuffer(json.dumps(doc).encode(), np.uint8), **arrays}
    with zipfile.ZipFile(good) as z, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as w:
        for name in z.namelist():
            key = name.removesuffix(".npy")
            w.writestr(name, _npy(members[key]) if key in members else z.read(name))
    return out


def _flip_a_stored_byte(doc: dict, arrays: dict) -> None:
    arrays["source_bytes"][500] ^= 0x01


def _not_bvh_but_hashed(doc: dict, arrays: dict) -> None:
    data = b"HIERARCHY\nnonsense\n" * 10
    first = doc["sources"]["files"][0]
    first["sha256"] = hashlib.sha256(data).hexdigest()
    rest = arrays["source_bytes"][arrays["source_ptr"][1] :]
    arrays["source_bytes"] = np.concatenate([np.frombuffer(data, np.uint8), rest])
    arrays["source_ptr"] = arrays["source_ptr"] - arrays["source_ptr"][1] + len(data)
    arrays["source_ptr"][0] = 0


CRAFTED: dict[str, tuple[Callable[[dict, dict], None], str]] = {
    "a stored byte flipped": (_flip_a_stored_byte, "does not match its sha256"),
    "a file name with a path": (
        lambda d, a: d["sources"]["files"][0].update(name="../../etc/passwd"),
        "not a plain file name",
    ),
    "offsets past the bytes": (
        lambda d, a: a.update(source_ptr=a["source_ptr"] + 7),
        "source_ptr does not index",
    ),
    "sources not a table": (lambda d, a: d.update(sources=5), "inconsistent sources"),
    "a clip from no file": (
        lambda d, a: d["sources"]["clips"][0].update(file=99),
        "name a source file",
    ),
    "a mirror plane of NaN": (
        lambda d, a: d["sources"]["clips"][0].update(mirror=[float("nan"), 0, 0]),
        "finite",
    ),
    "sources of other clips": (
        lambda d, a: d["sources"]["clips"][0].update(clip="Other"),
        "do not name its clips",
    ),
    "a carried file that is not BVH": (_not_bvh_but_hashed, "Male2_A1_Stand.bvh"),
}


@pytest.mark.parametrize("name", sorted(CRAFTED))
def test_crafted_sources_are_one_database_error(name: str, built, tmp_path: Path) -> None:
    edit, words = CRAFTED[name]
    path = _crafted(built[0], tmp_path / "crafted.npz", edit)
    with pytest.raises(dbfile.DatabaseError) as info:
        dbfile.load_with_clips(path)
    assert str(path) in str(info.value) and words in str(info.value), str(info.value)
