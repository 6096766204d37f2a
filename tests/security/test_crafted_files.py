"""Truncated, oversized and crafted BVH and database files through the public loaders.

Each must give one error of the loader's own type (``BvhError``, ``DatabaseError``)
naming the file, and nothing else: no other exception, no huge allocation (a database
member declaring more than it holds is refused before numpy allocates it).
"""

from __future__ import annotations

import io
import json
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sparring.server.motion import bvh
from sparring.server.search import build, dbfile, sources
from sparring.server.search.database import Database

# -- BVH ---------------------------------------------------------------------------

HEAD = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition "
HEAD += "Zrotation Xrotation Yrotation\n"
GOOD = (
    HEAD + "  JOINT Spine\n  {\n    OFFSET 0 10 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "    End Site\n    {\n      OFFSET 0 10 0\n    }\n  }\n}\n"
    "MOTION\nFrames: 2\nFrame Time: 0.0333\n"
    "0 90 0 0 0 0 0 0 0\n1 90 0 0 10 0 5 0 0\n"
)


def _chain(n: int) -> str:
    """A root with ``n`` joints nested one inside the other."""
    s = HEAD
    for i in range(n):
        s += f"JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 0\n"
    s += "End Site\n{\nOFFSET 0 1 0\n}\n" + "}\n" * n + "}\n"
    return s + "MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0\n"


def _siblings(n: int) -> str:
    joints = "".join(f"JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 0\n}}\n" for i in range(n))
    return HEAD + joints + "}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0\n"


BAD_BVH: dict[str, tuple[str | bytes, str]] = {
    "empty": ("", "no MOTION section"),
    "no hierarchy": ("MOTION\nFrames: 1\nFrame Time: 0.1\n0\n", "'HIERARCHY' was expected"),
    "cut in the hierarchy": (GOOD[:120] + "\nMOTION\n", "file ends where"),
    "cut in the frames": (GOOD[:-25], "truncated MOTION block"),
    "cut mid-line": (GOOD[:-8], "values on a frame line"),
    "extra frame": (GOOD + "0 0 0 0 0 0 0 0 0\n", "more frame lines"),
    "frames over the limit": (
        GOOD.replace("Frames: 2", f"Frames: {bvh.MAX_FRAMES + 1}"),
        f"outside 1..{bvh.MAX_FRAMES}",
    ),
    "zero frames": (GOOD.replace("Frames: 2", "Frames: 0"), "outside 1.."),
    "frames not a number": (GOOD.replace("Frames: 2", "Frames: 2e9"), "must be an integer"),
    "negative frame time": (GOOD.replace("0.0333", "-1"), "frame time must be positive"),
    "nan frame time": (GOOD.replace("0.0333", "nan"), "frame time must be positive"),
    "joints over the limit": (_siblings(bvh.MAX_JOINTS + 5), f"more than {bvh.MAX_JOINTS} joints"),
    "seven channels": (GOOD.replace("CHANNELS 3", "CHANNELS 7"), "channel count must be 0 to 6"),
    "unknown channel": (
        GOOD.replace("Yrotation\n    End", "Wrotation\n    End"),
        "unknown channel",
    ),
    "repeated channel": (
        GOOD.replace(
            "Zrotation Xrotation Yrotation\n    End", "Zrotation Zrotation Yrotation\n    End"
        ),
        "repeated channel",
    ),
    "duplicate name": (GOOD.replace("JOINT Spine", "JOINT Hips"), "used twice"),
    "second root": (GOOD.replace("MOTION", "ROOT Again\n{\n}\nMOTION", 1), "second ROOT"),
    "unbalanced braces": (GOOD.replace("  }\n}\n", "  }\n"), "file ends where"),
    "inf offset": (GOOD.replace("OFFSET 0 10 0", "OFFSET 0 inf 0", 1), "not finite"),
    "nan value": (GOOD.replace("1 90 0 0 10", "1 nan 0 0 10"), "not finite"),
    "huge value": (GOOD.replace("1 90 0 0 10", "1 1e999 0 0 10"), "not finite"),
    "word for a value": (GOOD.replace("1 90 0 0 10", "1 ninety 0 0 10"), "not a number"),
    "binary": (b"\x89PNG\r\n\x1a\n" + bytes(range(256)), "not a text file"),
    "latin-1": (GOOD.replace("Spine", "Spïne").encode("latin-1"), "not a text file"),
}


@pytest.mark.parametrize("name", sorted(BAD_BVH))
def test_a_bad_bvh_file_is_one_bvh_error_naming_the_file_and_line(
    name: str, tmp_path: Path
) -> None:
    content, words = BAD_BVH[name]
    path = tmp_path / "crafted.bvh"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    with pytest.raises(bvh.BvhError) as info:
        bvh.read(path)
    assert words in str(info.value)
    assert str(info.value).startswith(f"{path}:")
    assert info.value.line >= 0  # 0 when the file ends before its first line is read


def test_the_reference_bvh_reads() -> None:
    motion = bvh.parse(GOOD)
    assert motion.lrot.shape == (2, 2, 4)


def test_a_deep_chain_of_joints_parses_and_a_deeper_one_is_a_bvh_error() -> None:
    # The hierarchy is read with an explicit stack: depth is bounded by MAX_JOINTS only.
    deep = bvh.parse(_chain(bvh.MAX_JOINTS - 4))
    assert deep.skeleton.n_joints == bvh.MAX_JOINTS - 3
    assert int(deep.skeleton.depth.max()) == bvh.MAX_JOINTS - 4
    with pytest.raises(bvh.BvhError, match=f"more than {bvh.MAX_JOINTS} joints"):
        bvh.parse(_chain(bvh.MAX_JOINTS + 10))


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cut=st.integers(0, len(GOOD) - 1), junk=st.text(max_size=8))
def test_any_truncated_or_spliced_bvh_text_is_a_bvh_error_or_a_motion(cut: int, junk: str) -> None:
    text = GOOD[:cut] + junk + GOOD[cut + len(junk) :]
    try:
        motion = bvh.parse(text)
    except bvh.BvhError:
        return
    assert np.isfinite(motion.lrot).all() and np.isfinite(motion.lpos_m).all()


# -- database files ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def good_db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("db") / "good.npz"
    dbfile.save(build.build(*sources.from_library()), path)
    return path


def _npy(arr: np.ndarray) -> bytes:
    out = io.BytesIO()
    np.save(out, arr, allow_pickle=True)
    return out.getvalue()


def _lying_npy(shape: tuple[int, ...]) -> bytes:
    """A .npy header declaring ``shape`` float32, followed by 64 bytes of data."""
    out = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        out, {"descr": "<f4", "fortran_order": False, "shape": shape}
    )
    return out.getvalue() + bytes(64)


def _variant(good: Path, out: Path, **members: bytes) -> Path:
    """``good`` with some members replaced (name without .npy) or removed (b"")."""
    with zipfile.ZipFile(good) as z, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as w:
        for name in z.namelist():
            data = members.get(name.removesuffix(".npy"), z.read(name))
            if data:
                w.writestr(name, data)
    return out


def _header(good: Path) -> dict[str, object]:
    with np.load(good) as z:
        doc: dict[str, object] = json.loads(bytes(z["header"]).decode())
    return doc


def _json_npy(doc: object) -> bytes:
    raw = doc if isinstance(doc, bytes) else json.dumps(doc).encode()
    return _npy(np.frombuffer(raw, dtype=np.uint8))


Craft = Callable[[Path], dict[str, bytes]]
BAD_DB: dict[str, tuple[Craft, str]] = {
    "missing array": (lambda g: {"poses": b""}, "not a readable database file"),
    "missing header": (lambda g: {"header": b""}, "not a readable database file"),
    "header not json": (lambda g: {"header": _npy(np.zeros(5))}, "unreadable header"),
    "header not utf-8": (
        lambda g: {"header": _npy(np.frombuffer(b"\xff\xfe{", np.uint8))},
        "unreadable header",
    ),
    "other format": (lambda g: {"header": _json_npy({"format": "x"})}, "not a sparring-search-db"),
    "header a list": (lambda g: {"header": _json_npy([1, 2])}, "not a sparring-search-db"),
    "clips not a list": (
        lambda g: {"header": _json_npy({**_header(g), "clips": 5})},
        "inconsistent database",
    ),
    "clip with an unknown field": (
        lambda g: {"header": _json_npy({**_header(g), "clips": [{"evil": 1}]})},
        "inconsistent database",
    ),
    "height a word": (
        lambda g: {"header": _json_npy({**_header(g), "actor_height_m": "tall"})},
        "inconsistent database",
    ),
    "negative height": (
        lambda g: {"header": _json_npy({**_header(g), "actor_height_m": -1.7})},
        "actor height must be positive",
    ),
    "pickled object array": (
        lambda g: {"poses": _npy(np.array([{"a": 1}], dtype=object))},
        "Object arrays cannot be loaded",
    ),
    "misshapen array": (lambda g: {"weights": _npy(np.ones(3))}, "inconsistent database"),
    "indices past the poses": (
        lambda g: {"group_leaves": _npy(np.load(g)["group_leaves"] + 10**6)},
        "inconsistent database",
    ),
    "array shorter than declared": (
        lambda g: {"poses": _lying_npy((10**8, 3))},
        "more than it holds",
    ),
    "npy header over numpy's limit": (
        lambda g: {"poses": b"\x93NUMPY\x02\x00" + (200000).to_bytes(4, "little") + b" " * 200000},
        "not a readable database file",
    ),
}


@pytest.mark.parametrize("name", sorted(BAD_DB))
def test_a_crafted_database_is_one_database_error_naming_the_file(
    name: str, good_db: Path, tmp_path: Path
) -> None:
    craft, words = BAD_DB[name]
    path = _variant(good_db, tmp_path / "crafted.npz", **craft(good_db))
    with pytest.raises(dbfile.DatabaseError) as info:
        dbfile.load(path)
    assert str(path) in str(info.value)
    assert words in str(info.value)


def test_the_reference_database_loads(good_db: Path) -> None:
    assert isinstance(dbfile.load(good_db), Database)


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_any_truncated_or_flipped_database_file_is_a_database_error_or_loads(
    good_db: Path, tmp_path_factory: pytest.TempPathFactory, data: st.DataObject
) -> None:
    raw = bytearray(good_db.read_bytes())
    cut = data.draw(st.integers(0, len(raw)))
    flips = data.draw(st.lists(st.integers(0, len(raw) - 1), max_size=4))
    for i in flips:
        raw[i] ^= 0xFF
    path = tmp_path_factory.mktemp("fuzz") / "f.npz"
    path.write_bytes(bytes(raw[:cut]))
    try:
        dbfile.load(path)
    except dbfile.DatabaseError as exc:
        assert str(path) in str(exc)


def test_a_deeply_nested_header_is_a_database_error(good_db: Path, tmp_path: Path) -> None:
    deep = _json_npy(b"[" * 100_000 + b"]" * 100_000)
    path = _variant(good_db, tmp_path / "deep.npz", header=deep)
    with pytest.raises(dbfile.DatabaseError):
        dbfile.load(path)


def test_an_array_declaring_an_absurd_shape_is_a_database_error(
    good_db: Path, tmp_path: Path
) -> None:
    path = _variant(good_db, tmp_path / "lie.npz", poses=_lying_npy((10**15,)))
    with pytest.raises(dbfile.DatabaseError):
        dbfile.load(path)


@pytest.mark.parametrize("what", ["infinite height", "nan poses"])
def test_crafted_contents_are_refused_at_load(what: str, good_db: Path, tmp_path: Path) -> None:
    with np.load(good_db) as z:
        members = {
            "infinite height": {
                "header": _json_npy({**_header(good_db), "actor_height_m": float("inf")})
            },
            "nan poses": {"poses": _npy(np.full(z["poses"].shape, np.nan, np.float32))},
        }[what]
    path = _variant(good_db, tmp_path / "contents.npz", **members)
    with pytest.raises(dbfile.DatabaseError):
        dbfile.load(path)
