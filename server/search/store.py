"""The clips a database file carries, so it needs no motions folder beside it.

Each source BVH file is kept byte for byte (the file's deflate compresses captures
about 2.5x: ACCAD Male2's 28 clips, 1.7 MB of text, add 0.66 MB) with its sha256 and
the length unit guessed at build; each database clip names the file it is made from,
its annotated support joint, and, for a mirrored copy, the mirror plane
(``sparring.server.motion.mirror``), so a copy costs no bytes and is derived at load.

Embedding rather than naming the files by hash: a database then works wherever it is
copied (``sparring strike --db X`` on another machine, the planning process), and the
hashes still tell whether a ``--motions`` folder given beside it is the one it was
built from. The bytes, not parsed arrays: they are what the hash is of, the parser
checks them at load like any file, and text compresses far better than float64.
"""

from __future__ import annotations

import hashlib
import itertools
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import bvh, mirror
from sparring.server.motion.motion import Motion

MIRROR_SUFFIX = "~mirror"


class SourceError(ValueError):
    """A source of a database that is unusable, missing or not the one it was built from."""


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@dataclass(frozen=True)
class SourceFile:
    """One BVH file: its name in the motions folder, sha256 (hex), metres per file unit."""

    name: str
    sha256: str
    scale: float

    def __post_init__(self) -> None:
        if (
            not isinstance(self.name, str)
            or self.name in ("", ".", "..")
            or (Path(self.name).name != self.name or "\\" in self.name)
        ):
            raise SourceError(f"source file name {self.name!r} is not a plain file name")
        if not (isinstance(self.sha256, str) and len(self.sha256) == 64):
            raise SourceError(f"{self.name}: sha256 {self.sha256!r} is not 64 hex digits")
        if not (isinstance(self.scale, float) and math.isfinite(self.scale) and self.scale > 0):
            raise SourceError(f"{self.name}: unit scale {self.scale!r} is not a positive number")


@dataclass(frozen=True)
class ClipSource:
    """How database clip ``clip`` is made: from ``files[file]``, mirrored in ``plane``
    if it is a mirrored copy; ``support_joint`` as annotated (None: detected)."""

    clip: str
    file: int
    support_joint: str | None = None
    plane: mirror.Plane | None = None

    def to_dict(self) -> dict[str, Any]:
        plane = self.plane
        return {
            "clip": self.clip, "file": self.file, "support_joint": self.support_joint,
            "mirror": None if plane is None else [plane.facing_rad, *plane.centre_xz],
        }  # fmt: skip

    @staticmethod
    def from_dict(d: Mapping[str, Any]) -> ClipSource:
        m, support = d["mirror"], d["support_joint"]
        if not (isinstance(d["clip"], str) and type(d["file"]) is int):
            raise SourceError(f"clip source {dict(d)!r}: clip must be a name, file an index")
        if support is not None and not isinstance(support, str):
            raise SourceError(f"{d['clip']}: support joint {support!r} is not a name")
        plane = None if m is None else mirror.Plane(float(m[0]), (float(m[1]), float(m[2])))
        return ClipSource(d["clip"], d["file"], support, plane)


@dataclass(frozen=True, eq=False)
class ClipStore:
    """Source files with their bytes (``data[i]`` is ``files[i]``) and the clips made of them."""

    files: tuple[SourceFile, ...]
    data: tuple[bytes, ...]
    clips: tuple[ClipSource, ...]

    def __post_init__(self) -> None:
        if len(self.files) != len(self.data):
            raise SourceError(f"{len(self.files)} source files but {len(self.data)} contents")
        bad = [c.clip for c in self.clips if not 0 <= c.file < len(self.files)]
        if bad:
            raise SourceError(f"clips {bad} name a source file that is not there")
        if len({c.clip for c in self.clips}) != len(self.clips):
            raise SourceError("two clips share a name")

    def header(self) -> dict[str, Any]:
        files = [{"name": f.name, "sha256": f.sha256, "scale": f.scale} for f in self.files]
        return {"files": files, "clips": [c.to_dict() for c in self.clips]}

    def arrays(self) -> dict[str, NDArray[np.generic]]:
        """``source_bytes`` (every file's bytes, concatenated) and ``source_ptr`` offsets."""
        ptr = np.cumsum([0, *(len(d) for d in self.data)], dtype=np.int64)
        blob = np.frombuffer(b"".join(self.data), dtype=np.uint8)
        return {"source_bytes": blob, "source_ptr": ptr}

    @staticmethod
    def parse(doc: Mapping[str, Any], blob: NDArray[Any], ptr: NDArray[Any]) -> ClipStore:
        """A store from its header entry and arrays (SourceError if they disagree)."""
        files = tuple(SourceFile(str(f["name"]), f["sha256"], f["scale"]) for f in doc["files"])
        ptr = np.asarray(ptr)
        if (
            ptr.dtype.kind != "i" or ptr.shape != (len(files) + 1,) or ptr[0] != 0
            or ptr[-1] != blob.size or np.any(np.diff(ptr) < 0) or blob.dtype != np.uint8
        ):  # fmt: skip
            raise SourceError("source_ptr does not index source_bytes")
        raw = blob.tobytes()
        data = tuple(raw[a:b] for a, b in itertools.pairwise(ptr.tolist()))
        store = ClipStore(files, data, tuple(ClipSource.from_dict(c) for c in doc["clips"]))
        store.check_contents()
        return store

    def check_contents(self) -> None:
        """Every carried file still hashes to its recorded sha256."""
        for f, d in zip(self.files, self.data, strict=True):
            if sha256(d) != f.sha256:
                raise SourceError(f"{f.name}: the stored copy does not match its sha256")

    def check_folder(self, folder: str | Path) -> None:
        """The files in ``folder`` are the ones the database was built from (SourceError
        naming the first that is missing or differs, and how many more do)."""
        problems = [p for p in (self._problem(Path(folder), f) for f in self.files) if p]
        if problems:
            more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
            raise SourceError(problems[0] + more)

    @staticmethod
    def _problem(folder: Path, f: SourceFile) -> str | None:
        path = folder / f.name
        try:
            found = sha256(path.read_bytes())
        except FileNotFoundError:
            return f"{path}: missing (the database was built from it)"
        except OSError as exc:
            return f"{path}: unreadable ({exc.strerror})"
        if found != f.sha256:
            return (
                f"{path}: changed since the database was built "
                f"(sha256 {found[:12]}... on disk, {f.sha256[:12]}... when built)"
            )
        return None

    def motions(self) -> dict[str, Motion]:
        """Every clip's motion by name, in metres (mirrored copies derived)."""
        parsed = {
            i: parse_source(f, d)
            for i, (f, d) in enumerate(zip(self.files, self.data, strict=True))
        }
        return {c.clip: _made(c, parsed[c.file]) for c in self.clips}

    def support_joints(self) -> dict[str, str | None]:
        return {c.clip: c.support_joint for c in self.clips}


def parse_source(f: SourceFile, data: bytes) -> Motion:
    """The motion of a source file's bytes, in metres (BvhError, SourceError)."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SourceError(f"{f.name}: not a text file ({exc.reason})") from None
    return bvh.parse(text, source=f.name, scale=f.scale)


def _made(c: ClipSource, motion: Motion) -> Motion:
    return motion if c.plane is None else mirror.mirror(motion, c.plane)


def from_sources(
    entries: Iterable[tuple[SourceFile, bytes]], clips: Iterable[ClipSource]
) -> ClipStore:
    """A store of ``(file, bytes)`` pairs and the clips made of them."""
    pairs = list(entries)
    return ClipStore(tuple(f for f, _ in pairs), tuple(d for _, d in pairs), tuple(clips))
