"""The database file: a numpy ``.npz`` of plain arrays plus a JSON header, no pickle.

Layout: every array field of ``Database`` under its own name, and ``header``, a
uint8 array holding UTF-8 JSON ``{"format": "sparring-search-db", "version": 2,
"actor_height_m", "clips": [...]}``. Loading uses ``allow_pickle=False``, so a file
cannot run code; any damage (not a zip, truncated, missing or misshapen array,
other format or version) is one ``DatabaseError`` naming the file.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

import numpy as np

from sparring.server.search.database import ClipInfo, Database

FORMAT = "sparring-search-db"
#: 2: postures from the adaptation's representation, root frames facing where the
#: fighter faces (version 1 files hold pelvis-heading position clouds: rebuild them).
VERSION = 2
MAX_BYTES = 4 << 30  # a 1000x library is about 0.2 GB; a file declaring more is refused
_ARRAYS = tuple(f.name for f in fields(Database) if f.name not in ("actor_height_m", "clips"))


class DatabaseError(ValueError):
    """A database file that cannot be used: names the file and the reason."""


ParseError = DatabaseError


def save(db: Database, path: str | Path) -> None:
    """Write ``db`` to ``path`` (conventionally ``*.npz``; written as given)."""
    header = {
        "format": FORMAT,
        "version": VERSION,
        "actor_height_m": db.actor_height_m,
        "clips": [asdict(c) for c in db.clips],
    }
    blob = np.frombuffer(json.dumps(header).encode("utf-8"), dtype=np.uint8)
    with open(path, "wb") as fh:
        np.savez_compressed(fh, header=blob, **{name: getattr(db, name) for name in _ARRAYS})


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


def load(path: str | Path) -> Database:
    """Read a database file (``DatabaseError`` naming it if it is unusable)."""
    path = Path(path)
    try:
        _check_members(path)
        with np.load(path, allow_pickle=False) as z:
            doc = _header(z["header"], path)
            arrays = {name: z[name] for name in _ARRAYS}
    except DatabaseError:
        raise
    except FileNotFoundError:
        raise DatabaseError(f"{path}: no such database file") from None
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise DatabaseError(
            f"{path}: not a readable database file ({type(exc).__name__}: {exc})"
        ) from None
    try:
        clips = tuple(ClipInfo(**c) for c in doc["clips"])
        db = Database(actor_height_m=float(doc["actor_height_m"]), clips=clips, **arrays)
        _check_values(db, path)
        _ = db.index  # the query layout at load (``sparring serve`` start), not mid-fight
        return db
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise DatabaseError(f"{path}: inconsistent database ({exc})") from None
