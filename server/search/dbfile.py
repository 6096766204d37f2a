"""The database file: a numpy ``.npz`` of plain arrays plus a JSON header, no pickle.

Layout: every array field of ``Database`` under its own name, and ``header``, a
uint8 array holding UTF-8 JSON ``{"format": "sparring-search-db", "version": 3,
"actor_height_m", "clips": [...], "sources": {...}}``; ``sources`` and the arrays
``source_bytes``/``source_ptr`` are the clips' own BVH files (``store``), so the file
is all a planner needs. Loading uses ``allow_pickle=False``, so a file cannot run
code; any damage (not a zip, truncated, missing or misshapen array, other format or
version, a carried clip that does not parse) is one ``DatabaseError`` naming the file.

``load`` gives the search database alone (``sparring search``); ``load_with_clips``
also parses and checks every clip, against a motions folder if one is given: it is
what a planner, or a start-up check, calls.
"""

from __future__ import annotations

import json
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from sparring.server.motion import bvh, units
from sparring.server.motion.motion import Motion
from sparring.server.search import store as st
from sparring.server.search.database import ClipInfo, Database

FORMAT = "sparring-search-db"
#: 3: the clips' BVH files inside (version 2 needed their folder beside it; version 1
#: held pelvis-heading position clouds): older files are rebuilt, not converted.
VERSION = 3
MAX_BYTES = 4 << 30  # a 1000x library is about 0.2 GB; a file declaring more is refused
# What reading a damaged file raises besides zipfile's and numpy's own errors: zlib's
# for a flipped bit in a deflate stream, NotImplementedError for nonsense zip flags.
_DAMAGE = (
    OSError,
    ValueError,
    KeyError,
    EOFError,
    zipfile.BadZipFile,
    zlib.error,
    NotImplementedError,
)
_ARRAYS = tuple(f.name for f in fields(Database) if f.name not in ("actor_height_m", "clips"))
_STORE_ARRAYS = ("source_bytes", "source_ptr")


class DatabaseError(ValueError):
    """A database file that cannot be used: names the file and the reason."""


ParseError = DatabaseError


def save(db: Database, path: str | Path, store: st.ClipStore | None = None) -> None:
    """Write ``db`` to ``path`` (conventionally ``*.npz``; written as given), with the
    ``store`` of its clips (None: a file that needs ``--motions`` to plan)."""
    if store is not None and [c.clip for c in store.clips] != [c.name for c in db.clips]:
        raise ValueError("the clip store does not hold the database's clips in its order")
    header = {
        "format": FORMAT,
        "version": VERSION,
        "actor_height_m": db.actor_height_m,
        "clips": [asdict(c) for c in db.clips],
        "sources": None if store is None else store.header(),
    }
    blob = np.frombuffer(json.dumps(header).encode("utf-8"), dtype=np.uint8)
    arrays = {name: getattr(db, name) for name in _ARRAYS} | (store.arrays() if store else {})
    with open(path, "wb") as fh:
        np.savez_compressed(fh, header=blob, **arrays)


def _header(raw: Any, path: Path) -> dict[str, Any]:
    try:
        doc = json.loads(bytes(np.asarray(raw, dtype=np.uint8)).decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, TypeError, RecursionError) as exc:
        raise DatabaseError(f"{path}: unreadable header ({type(exc).__name__})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise DatabaseError(f"{path}: not a {FORMAT} file")
    if doc.get("version") != VERSION:
        raise DatabaseError(
            f"{path}: database format version {doc.get('version')!r}, this program reads "
            f"version {VERSION}: rebuild it with `sparring db build`"
        )
    return doc


def _check_members(path: Path) -> None:
    """Refuse arrays whose declared size the member cannot hold, before numpy allocates them."""
    with zipfile.ZipFile(path) as zf:
        total = 0
        for info in zf.infolist():
            with zf.open(info) as fh:
                major, _ = np.lib.format.read_magic(fh)
                read = (
                    np.lib.format.read_array_header_1_0
                    if major == 1
                    else np.lib.format.read_array_header_2_0
                )
                shape, _, dtype = read(fh)
            declared = int(np.prod(shape, dtype=np.float64)) * dtype.itemsize
            total += declared
            if declared > info.file_size or total > MAX_BYTES:
                raise DatabaseError(
                    f"{path}: member {info.filename!r} declares {shape} {dtype}, more than it holds"
                )


def _check_values(db: Database, path: Path) -> None:
    if not (np.isfinite(db.actor_height_m) and 0.3 < db.actor_height_m < 3.0):
        raise DatabaseError(f"{path}: actor height {db.actor_height_m!r} m is not a person's")
    for name in _ARRAYS:
        a = getattr(db, name)
        if a.dtype.kind != "f":
            continue
        # Boxes of clips with no strike are empty: (+inf, -inf). Nothing else may be infinite.
        bad = np.isnan(a) if name.endswith("_box_m") else ~np.isfinite(a)
        if np.any(bad):
            raise DatabaseError(f"{path}: array {name!r} has non-finite values")


def _read(path: Path, extra: tuple[str, ...] = ()) -> tuple[dict[str, Any], dict[str, Any]]:
    """The header, the arrays ``_ARRAYS`` and those of ``extra`` the file has
    (DatabaseError if it is unreadable)."""
    try:
        _check_members(path)
        with np.load(path, allow_pickle=False) as z:
            doc = _header(z["header"], path)
            present = tuple(n for n in extra if n in z.files)
            return doc, {name: z[name] for name in _ARRAYS + present}
    except DatabaseError:
        raise
    except FileNotFoundError:
        raise DatabaseError(f"{path}: no such database file") from None
    except _DAMAGE as exc:
        raise DatabaseError(
            f"{path}: not a readable database file ({type(exc).__name__}: {exc})"
        ) from None


def _database(doc: dict[str, Any], arrays: dict[str, Any], path: Path) -> Database:
    try:
        clips = tuple(ClipInfo(**c) for c in doc["clips"])
        db = Database(actor_height_m=float(doc["actor_height_m"]), clips=clips, **arrays)
        _check_values(db, path)
        _ = db.index  # the query layout at load (``sparring serve`` start), not mid-fight
        return db
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise DatabaseError(f"{path}: inconsistent database ({exc})") from None


def load(path: str | Path) -> Database:
    """Read a database file (``DatabaseError`` naming it if it is unusable)."""
    path = Path(path)
    return _database(*_read(path), path)


@dataclass(frozen=True, eq=False)
class Loaded:
    """A database with its clips: each clip's motion (metres) and annotated support
    joint (None: the pipeline detects it), by clip name."""

    db: Database
    motions: Mapping[str, Motion]
    support_joints: Mapping[str, str | None]


def load_with_clips(path: str | Path, motions_dir: str | Path | None = None) -> Loaded:
    """A database file and every clip it was built from, parsed and checked.

    The clips come from the file; ``motions_dir``, if given, must hold the very files
    they were built from (each missing or changed one is a DatabaseError naming it).
    A file saved without its clips takes them from ``motions_dir``.
    """
    path = Path(path)
    doc, arrays = _read(path, _STORE_ARRAYS)
    db = _database(doc, {k: arrays[k] for k in _ARRAYS}, path)
    try:
        if doc.get("sources") is None:
            return _from_folder(db, path, motions_dir)
        store = st.ClipStore.parse(doc["sources"], *(arrays[k] for k in _STORE_ARRAYS))
        if [c.clip for c in store.clips] != [c.name for c in db.clips]:
            raise st.SourceError("its sources do not name its clips")
        if motions_dir is not None:
            store.check_folder(motions_dir)
        return Loaded(db, store.motions(), store.support_joints())
    except DatabaseError:
        raise
    except (KeyError, TypeError, IndexError) as exc:
        raise DatabaseError(f"{path}: inconsistent sources ({type(exc).__name__}: {exc})") from None
    except ValueError as exc:  # SourceError, BvhError, a mirror that does not fit
        raise DatabaseError(f"{path}: {exc}") from None


def _from_folder(db: Database, path: Path, folder: str | Path | None) -> Loaded:
    """The clips of a file saved without them, read from ``folder/<clip>.bvh``."""
    if folder is None:
        raise DatabaseError(
            f"{path}: holds no clips: give the folder it was built from (--motions) "
            "or rebuild it with `sparring db build`"
        )
    motions = {}
    for c in db.clips:
        clip_path = Path(folder) / f"{c.name}.bvh"
        if Path(c.name).name != c.name:
            raise DatabaseError(f"{path}: clip name {c.name!r} is not a plain file name")
        if not clip_path.is_file():
            raise DatabaseError(f"{clip_path}: missing (clip {c.name} of {path})")
        motions[c.name] = bvh.read(clip_path, scale=units.guess_scale_file(clip_path))
    return Loaded(db, motions, {c.name: None for c in db.clips})
