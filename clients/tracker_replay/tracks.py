"""Head tracks to replay: recorded files (CSV or JSONL) or the synthetic user.

A recorded file gives one head sample per row: ``t_s, x_m, y_m, z_m, qx, qy, qz, qw``
(world frame, Y up, quaternion x,y,z,w). CSV files have that header line; JSONL
files have one object per line with those keys. Rows must be in time order.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sparring.clients.tracker_replay import synthetic
from sparring.server.motion import quat

COLUMNS = ("t_s", "x_m", "y_m", "z_m", "qx", "qy", "qz", "qw")


class ParseError(ValueError):
    """A recorded track that cannot be replayed: names the file and the line."""


@dataclass(frozen=True, eq=False)
class Track:
    """A head track: ``t_s`` ``(N,)`` increasing, ``pos_m`` ``(N, 3)``, ``quat`` ``(N, 4)``."""

    t_s: NDArray[np.float64]
    pos_m: NDArray[np.float64]
    quat: NDArray[np.float64]

    def __post_init__(self) -> None:
        n = self.t_s.shape[0]
        if self.t_s.shape != (n,) or self.pos_m.shape != (n, 3) or self.quat.shape != (n, 4):
            raise ValueError("a track needs t_s (N,), pos_m (N, 3), quat (N, 4)")
        if n < 2 or np.any(np.diff(self.t_s) <= 0):
            raise ValueError("a track needs at least two samples with increasing t_s")

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    def sample(self, t_s: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Pose at ``t_s`` seconds from the track's start (linear / slerp between rows)."""
        t = self.t_s[0] + float(np.clip(t_s, 0.0, self.duration_s))
        i = int(np.clip(np.searchsorted(self.t_s, t) - 1, 0, len(self.t_s) - 2))
        a = (t - self.t_s[i]) / (self.t_s[i + 1] - self.t_s[i])
        pos = (1 - a) * self.pos_m[i] + a * self.pos_m[i + 1]
        return pos, quat.slerp(self.quat[i], self.quat[i + 1], a)


def _rows_to_track(rows: list[tuple[int, list[float]]], path: Path) -> Track:
    if len(rows) < 2:
        raise ParseError(f"{path}: needs at least two samples, found {len(rows)}")
    data = np.array([r for _, r in rows], dtype=np.float64)
    bad = ~np.isfinite(data).all(axis=1)
    if bad.any():
        raise ParseError(f"{path}:{rows[int(np.argmax(bad))][0]}: a value is not finite")
    back = np.flatnonzero(np.diff(data[:, 0]) <= 0)
    if back.size:
        raise ParseError(f"{path}:{rows[int(back[0]) + 1][0]}: t_s does not increase")
    norms = np.linalg.norm(data[:, 4:], axis=1)
    if np.any(np.abs(norms - 1) > 1e-3):
        raise ParseError(
            f"{path}:{rows[int(np.argmax(np.abs(norms - 1) > 1e-3))][0]}: not a unit quaternion"
        )
    return Track(data[:, 0], data[:, 1:4], quat.normalize(data[:, 4:]))


def _read_csv(path: Path) -> list[tuple[int, list[float]]]:
    with path.open(newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None or tuple(h.strip() for h in header) != COLUMNS:
            raise ParseError(f"{path}:1: the header must be {','.join(COLUMNS)}")
        rows = []
        for line, row in enumerate(reader, start=2):
            if len(row) != len(COLUMNS):
                raise ParseError(f"{path}:{line}: {len(row)} values, expected {len(COLUMNS)}")
            try:
                rows.append((line, [float(v) for v in row]))
            except ValueError:
                raise ParseError(f"{path}:{line}: not a number in {row}") from None
    return rows


def _read_jsonl(path: Path) -> list[tuple[int, list[float]]]:
    rows = []
    for line, text in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if not text.strip():
            continue
        try:
            obj = json.loads(text)
            rows.append((line, [float(obj[k]) for k in COLUMNS]))
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
            raise ParseError(f"{path}:{line}: {type(exc).__name__}: {exc}") from None
    return rows


def load(path: str | Path) -> Track:
    """A recorded track from a ``.csv`` or ``.jsonl`` file."""
    path = Path(path)
    reader = _read_jsonl if path.suffix in (".jsonl", ".ndjson") else _read_csv
    return _rows_to_track(reader(path), path)


def synthetic_track(duration_s: float = 120.0, rate_hz: float = 120.0) -> Track:
    """The synthetic user sampled at ``rate_hz`` for ``duration_s``."""
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    pos, rot = synthetic.head_pose(t)
    return Track(t, pos, rot)
