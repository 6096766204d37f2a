"""A database built with --mirror: Bandai's right kick gives the left kick it lacks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sparring.server.cli import main
from sparring.server.motion import bvh, kinematics, mirror, quat, units
from sparring.server.search import dbfile, store
from tests.conftest import MOCAP

BANDAI = MOCAP / "bandai-namco-1"
KICK = "dataset-1_kick_normal_001"
TARGET = "0.2,1.0,0.7"  # ahead and to the fighter's left, chest high


@pytest.fixture(scope="module")
def dbs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("mirror")
    out = {"plain": root / "bandai.npz", "mirrored": root / "bandai-mirrored.npz"}
    assert main(["db", "build", str(BANDAI), "--out", str(out["plain"])]) == 0
    assert main(["db", "build", str(BANDAI), "--mirror", "--out", str(out["mirrored"])]) == 0
    return out


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    capsys.readouterr()
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_every_one_sided_clip_gets_a_mirrored_copy(dbs: dict[str, Path]) -> None:
    plain = {c.name: c for c in dbfile.load(dbs["plain"]).clips}
    mirrored = {c.name: c for c in dbfile.load(dbs["mirrored"]).clips}
    assert not any(c.kind == "kick" and c.side == "left" for c in plain.values())
    sided = [n for n, c in plain.items() if c.side is not None]
    assert sorted(mirrored) == sorted([*plain, *(n + store.MIRROR_SUFFIX for n in sided)])
    copy = mirrored[KICK + store.MIRROR_SUFFIX]
    assert (copy.kind, copy.side, copy.strike_joint) == ("kick", "left", "Toes_L")
    assert copy.contact_frame == plain[KICK].contact_frame


def test_without_mirroring_kick_left_is_refused(
    dbs: dict[str, Path], tmp_path: Path, capsys
) -> None:
    args = ("--order", "kick-left", "--target", TARGET, "--out", str(tmp_path / "o.bvh"))
    code, _, err = _run(capsys, "strike", "--db", str(dbs["plain"]), *args)
    assert code == 2 and "no clip for kick-left" in err


def test_search_answers_kick_left_with_the_mirrored_kick(dbs: dict[str, Path], capsys) -> None:
    code, out, err = _run(
        capsys, "search", "--db", str(dbs["mirrored"]), "--order", "kick-left", "--target",
        TARGET, "--json",
    )  # fmt: skip
    assert code == 0, err
    assert json.loads(out)["clip"] == KICK + store.MIRROR_SUFFIX


def test_strike_kicks_left_within_a_centimetre(
    dbs: dict[str, Path], tmp_path: Path, capsys
) -> None:
    out_bvh = tmp_path / "kick-left.bvh"
    code, out, err = _run(
        capsys, "strike", "--db", str(dbs["mirrored"]), "--order", "kick-left", "--target",
        TARGET, "--out", str(out_bvh), "--json",
    )  # fmt: skip
    assert code == 0, err
    report = json.loads(out)
    assert report["clip"] == KICK + store.MIRROR_SUFFIX and report["reachable"]
    assert report["effector_joint"].startswith("Left") and report["error_m"] < 0.01
    # an independent reading of the written file: the left toe is on the target at contact
    m = bvh.read(out_bvh)
    f = report["contact_frame"]
    toe = kinematics.positions(m)[f, m.skeleton.index(report["effector_joint"])]
    np.testing.assert_allclose(toe, [0.2, 1.0, 0.7], atol=0.01)


def test_the_copy_is_derived_from_the_carried_file(dbs: dict[str, Path]) -> None:
    loaded = dbfile.load_with_clips(dbs["mirrored"])
    st = dbfile_store(dbs["mirrored"])
    plane = next(c.plane for c in st.clips if c.clip == KICK + store.MIRROR_SUFFIX)
    assert plane is not None
    path = BANDAI / f"{KICK}.bvh"
    original = bvh.read(path, scale=units.guess_scale_file(path))
    copy = loaded.motions[KICK + store.MIRROR_SUFFIX]
    sigma = mirror.side_permutation(original.skeleton)
    turn = quat.yaw_rotation(np.float64(-plane.facing_rad))
    centre = np.array([plane.centre_xz[0], 0.0, plane.centre_xz[1]])
    before = quat.apply(turn, kinematics.positions(original) - centre)
    after = quat.apply(turn, kinematics.positions(copy) - centre)
    np.testing.assert_allclose(after, before[:, sigma] * mirror.POLAR, atol=1e-9)


def dbfile_store(path: Path) -> store.ClipStore:
    with np.load(path) as z:
        doc = json.loads(bytes(z["header"]).decode())
        return store.ClipStore.parse(doc["sources"], z["source_bytes"], z["source_ptr"])
