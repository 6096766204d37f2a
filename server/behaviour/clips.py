"""Clips as the behaviour plays them: on the current character, in the fighter's root frame.

A clip is authored (or captured) on the library's actor. ``ClipLibrary`` keeps each
clip's motion and annotation; ``on_character`` gives the motion for a character of
the same topology with the root's trajectory re-anchored (frame 0 over the origin,
facing +Z) and scaled by the ratio of hip heights, so steps are as long as that
character's legs. Limb rotations are kept, which is exact for the topology shared
by the built-in actor and characters; the adaptation module then fixes the feet
and the strike point.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import humanoid
from sparring.server.motion.characters import Character
from sparring.server.motion.motion import Motion


@dataclass(frozen=True)
class ClipEntry:
    """A clip and what is known of it (type, side, level, contact frame, strike joint...)."""

    name: str
    motion: Motion
    kind: str  # kick | punch | guard | step | defence
    side: str | None
    contact_frame: int | None = None
    strike_joint: str | None = None
    support_joint: str | None = None
    level: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ClipLibrary:
    actor: Character
    clips: dict[str, ClipEntry]

    def __post_init__(self) -> None:
        missing = {"guard", "step-forward", "step-back", "step-left", "step-right"} - set(
            self.clips
        )
        if missing:
            raise ValueError(f"the motion library lacks {sorted(missing)}")

    def defences(self) -> list[ClipEntry]:
        """Every defence clip (blocks, slips, ducks), by name."""
        return sorted((c for c in self.clips.values() if c.kind == "defence"), key=lambda c: c.name)

    def strikes(self, order: str) -> list[ClipEntry]:
        """Every strike clip that can serve ``order`` (e.g. ``"kick-left"``)."""
        kind, side = order.split("-")
        return [c for c in self.clips.values() if c.kind == kind and c.side == side]


def anchored(motion: Motion) -> Motion:
    """The motion moved on the floor so that frame 0's root is over the origin."""
    lpos = motion.lpos_m.copy()
    lpos[:, 0, [0, 2]] -= motion.lpos_m[0, 0, [0, 2]]
    return Motion(motion.skeleton, motion.lrot, lpos, motion.frame_time_s)


def leg_ratio(actor: Character, character: Character) -> float:
    """Hip height of ``character`` over the actor's: how root motion scales."""
    return humanoid.hips_height_m(character.segments_m) / humanoid.hips_height_m(actor.segments_m)


def on_character(motion: Motion, actor: Character, character: Character) -> Motion:
    """``motion`` (on the actor, anchored) replayed on ``character``'s skeleton."""
    k = leg_ratio(actor, character)
    skel = character.skeleton
    lpos = np.broadcast_to(skel.offsets_m, (motion.n_frames, skel.n_joints, 3)).copy()
    lpos[:, 0] = motion.root_pos_m * k
    return Motion(skel, motion.lrot, lpos, motion.frame_time_s)


def root_travel_m(motion: Motion) -> NDArray[np.float64]:
    """``(3,)`` floor displacement of the root from the first to the last frame (y = 0)."""
    d = motion.root_pos_m[-1] - motion.root_pos_m[0]
    return np.array([d[0], 0.0, d[2]])


def _defence_fields(info: Any) -> dict[str, Any]:
    if info.type != "defence":
        return {}
    return {"defence": info.defence, "zone": info.zone, "block_joint": info.block_joint,
            "cover_frame": info.cover_frame}  # fmt: skip


def builtin_library() -> ClipLibrary:
    """The built-in motion library (``server/library``) on its 1.75 m actor."""
    from sparring.server.library import catalog
    from sparring.server.motion import characters

    actor = characters.load(Path(str(resources.files("sparring.server.library") / "actor.json")))
    entries = {
        info.name: ClipEntry(
            info.name,
            catalog.load_motion(info.name),
            info.type,
            info.side,
            info.contact_frame,
            info.strike_joint,
            info.support_joint,
            info.level,
            _defence_fields(info),
        )
        for info in catalog.load_catalog()
    }
    return ClipLibrary(actor, entries)
