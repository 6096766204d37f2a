"""What a session showed, as BVH: each fighter's poses, one file per stretch of one character.

``Recorder.add`` after every tick keeps each fighter's streamed pose (root position and
local rotations, world frame) with the frame id; ``Recorder.write`` resamples each stretch at
the server's frame rate (extra ticks, when a plan is done or at a contact, fall between the
deadlines) and writes ``fighter<id>-<n>-<character>.bvh`` in metres, Y up, on the character's
own skeleton, beside a ``.json`` naming the character, its generation and the frame ids and
server times the stretch covers. A character switch starts the next file.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sparring.server.behaviour.world import World
from sparring.server.motion import bvh_write, quat
from sparring.server.motion.characters import Character
from sparring.server.motion.motion import Motion

Array = NDArray[np.float64]


@dataclass
class _Stretch:
    fighter_id: int
    character: Character
    generation: int
    t_s: list[float] = field(default_factory=list)
    frame_ids: list[int] = field(default_factory=list)
    roots: list[Array] = field(default_factory=list)
    lrots: list[Array] = field(default_factory=list)


def resample(t_s: Array, roots: Array, lrots: Array, rate_hz: float) -> tuple[Array, Array]:
    """Poses at ``t_s[0] + k / rate_hz``: roots ``(F, 3)`` lerped, rotations slerped."""
    grid = t_s[0] + np.arange(int(np.floor((t_s[-1] - t_s[0]) * rate_hz + 1e-9)) + 1) / rate_hz
    i = np.clip(np.searchsorted(t_s, grid, side="right") - 1, 0, max(len(t_s) - 2, 0))
    j = np.minimum(i + 1, len(t_s) - 1)
    span = np.where(j > i, t_s[j] - t_s[i], 1.0)
    a = np.clip((grid - t_s[i]) / span, 0.0, 1.0)
    root = roots[i] + a[:, None] * (roots[j] - roots[i])
    w = np.broadcast_to(a[:, None], (len(a), lrots.shape[1]))
    return root, quat.slerp(lrots[i], lrots[j], w)


class Recorder:
    """Every fighter's streamed poses over a session, split where the character changes."""

    def __init__(self) -> None:
        self.stretches: list[_Stretch] = []
        self._open: dict[int, _Stretch] = {}

    def add(self, world: World, now_s: float, frame_id: int) -> None:
        for fid, fighter in world.fighters.items():
            s = self._open.get(fid)
            if s is None or s.generation != fighter.generation:
                s = _Stretch(fid, fighter.character, fighter.generation)
                self._open[fid] = s
                self.stretches.append(s)
            root, lrot = fighter.pose(now_s)
            if s.t_s and now_s <= s.t_s[-1]:
                continue  # a second tick at the same time shows the same pose
            s.t_s.append(now_s)
            s.frame_ids.append(frame_id)
            s.roots.append(np.array(root))
            s.lrots.append(np.array(lrot))

    def write(self, out_dir: str | Path, rate_hz: float) -> list[Path]:
        """One BVH and one JSON per stretch of two frames or more; the BVH paths."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        count: dict[int, int] = {}
        paths = []
        for s in (s for s in self.stretches if len(s.t_s) >= 2):
            n = count[s.fighter_id] = count.get(s.fighter_id, 0) + 1
            path = out / f"fighter{s.fighter_id}-{n:02d}-{s.character.name}.bvh"
            t = np.array(s.t_s)
            root, lrot = resample(t, np.array(s.roots), np.array(s.lrots), rate_hz)
            bvh_write.write(path, Motion.from_root(s.character.skeleton, root, lrot, 1 / rate_hz))
            path.with_suffix(".json").write_text(json.dumps(_side(s, rate_hz), indent=1))
            paths.append(path)
        return paths


def _side(s: _Stretch, rate_hz: float) -> dict[str, object]:
    return {
        "fighter_id": s.fighter_id,
        "character": s.character.name,
        "generation": s.generation,
        "rate_hz": rate_hz,
        "first_frame_id": s.frame_ids[0],
        "last_frame_id": s.frame_ids[-1],
        "start_s": s.t_s[0],
        "end_s": s.t_s[-1],
        "frame_ids": s.frame_ids,
        "t_s": s.t_s,
    }
