"""The fighter defends: an incoming strike of the user's answered by a fitted defence.

``Defender`` takes each ``strike_incoming`` threat for a fighter and decides, by the
difficulty level (1-5, ``DIFFICULTY``): whether to defend at all (a seeded draw against
the level's share, so a session replays the same) and after what reaction time. The
defence is chosen and fitted by ``defence.choose`` from the defence clips on the
fighter's character, with the strike's path in the fighter's root frame: a database's
captured defences once they are adapted onto that character (``captured``, handed in by
``use_captured``), else the library's; it starts on the first tick at or after detection
+ reaction (level 5: that very tick). A fighter defends from its guard, or blocks while
it steps (``blocks_only``: its feet are the step's, so it cannot slip or duck; fitted in
the frame of the body shown mid-step); while it strikes the threat is let through, with
that reason in the ``defence_skipped`` event.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from sparring.server.behaviour.clips import ClipLibrary, anchored, on_character
from sparring.server.defence import choose, hits
from sparring.server.defence.incoming import Threat
from sparring.server.motion import kinematics, quat
from sparring.server.motion.characters import Character
from sparring.server.motion.motion import Motion

if TYPE_CHECKING:
    from sparring.server.behaviour.captured import CapturedDefence

HOOK_FROM_M = 0.5  # a hook's last stretch, taken as coming from the side, a little ahead


@dataclass(frozen=True)
class Level:
    """What a difficulty level changes: reaction time (s) and share of strikes defended."""

    reaction_s: float
    share: float


DIFFICULTY = {
    1: Level(0.20, 0.3),
    2: Level(0.15, 0.5),
    3: Level(0.10, 0.7),
    4: Level(0.05, 0.85),
    5: Level(0.0, 1.0),
}


def cover_at(
    clip: str, defence: str, zone: str, fist: str | None, motion: Motion, frame: int,
    character: Character,
) -> choose.Cover:  # fmt: skip
    """``clip`` (``motion`` on ``character``, in its start's root frame) described at its
    cover ``frame``: a block's forearm middle (``fist``: its fist joint) and the head."""
    gpos = kinematics.positions(motion)[frame]
    forearm = None
    if fist:
        elbow = gpos[character.skeleton.index(fist.replace("Fist", "ForeArm"))]
        forearm = 0.5 * (elbow + gpos[character.skeleton.index(fist)])
    shape = hits.shape_of(character.skeleton.names, character.height_m)
    head = hits.head_centre(shape, gpos)
    trunk = [k for k, z in enumerate(shape.zones) if z == "trunk"]
    ends = np.stack((gpos[shape.a[trunk]], gpos[shape.b[trunk]]), axis=1)
    return choose.Cover(clip, defence, zone, fist, forearm, head, frame * motion.frame_time_s,
                        ends, shape.radius_m[trunk])  # fmt: skip


def covers(library: ClipLibrary, character: Character) -> list[choose.Cover]:
    """Every defence clip of ``library`` described on ``character`` at its cover frame."""
    out = []
    for entry in library.defences():
        motion = on_character(anchored(entry.motion), library.actor, character)
        x = entry.extra
        fist = x.get("block_joint")
        out.append(cover_at(entry.name, x["defence"], x["zone"], fist, motion,
                            int(x["cover_frame"]), character))  # fmt: skip
    return out


@dataclass(frozen=True, eq=False)
class Planned:
    """A defence to start at ``start_s`` against the strike seen at ``seen_s``; ``captured``:
    the captured defence on the character (None: the library's clip ``fit.cover.clip``)."""

    fit: choose.Fit
    seen_s: float
    start_s: float
    limb: str
    captured: CapturedDefence | None = None


class Defender:
    """Decides and schedules the fighters' defences (one at a time per fighter)."""

    def __init__(self, library: ClipLibrary, level: int, seed: int = 0) -> None:
        if level not in DIFFICULTY:
            raise ValueError(f"difficulty must be one of {sorted(DIFFICULTY)}, got {level}")
        self.library = library
        self.level = DIFFICULTY[level]
        self._rng = np.random.default_rng(seed)
        self._covers: dict[str, list[choose.Cover]] = {}
        self._captured: dict[str, dict[str, CapturedDefence]] = {}  # character -> clip -> it
        self.planned: dict[int, Planned] = {}

    def use_captured(self, character: str, defences: Sequence[CapturedDefence]) -> None:
        """Defend ``character`` with these captured defences (none: the library's)."""
        if not defences:
            return
        self._covers[character] = [c for d in defences for c in d.covers]
        self._captured[character] = {d.name: d for d in defences}

    def covers_of(self, character: Character) -> list[choose.Cover]:
        if character.name not in self._covers:
            self._covers[character.name] = covers(self.library, character)
        return self._covers[character.name]

    def consider(
        self, fid: int, threat: Threat, character: Character, root_m: NDArray[np.float64],
        yaw_rad: float, blocks_only: bool = False,
    ) -> str | None:  # fmt: skip
        """Plan a defence against ``threat``; None, or why there will be none."""
        if self._rng.random() >= self.level.share:
            return "not defended at this difficulty"
        to_root = quat.inv(quat.yaw_rotation(yaw_rad))
        pos = quat.apply(to_root, threat.pos_m - root_m)
        vel = quat.apply(to_root, threat.heading_m_s)
        s = character.height_m / hits.ACTOR_HEIGHT_M
        gap = (hits.HEAD_RADIUS_M * s) + hits.LIMB_RADIUS_M
        aim = quat.apply(to_root, threat.aim_m - root_m)
        if threat.curved:  # a hook comes round: it arrives from the side its hand is on
            pos = aim + HOOK_FROM_M * np.array([np.sign(pos[0] - aim[0]) or 1.0, 0.0, 0.3])
            vel = aim - pos
        covers = self.covers_of(character)
        if blocks_only:
            covers = [c for c in covers if c.defence == "block"]
        short = choose.intercept_m(threat.target, character.height_m)
        fit = choose.choose(covers, threat.target, pos, vel, gap, aim, short)
        if fit is None:
            return (
                "no block fits the strike's path while stepping"
                if blocks_only
                else ("no defence fits the strike's path")
            )
        start = threat.t_s + self.level.reaction_s
        captured = self._captured.get(character.name, {}).get(fit.cover.clip)
        self.planned[fid] = Planned(fit, threat.t_s, start, threat.limb, captured)
        return None

    def due(self, fid: int, now_s: float) -> Planned | None:
        """The defence fighter ``fid`` should start now, if any (taken off the plan)."""
        p = self.planned.get(fid)
        if p is None or now_s + 1e-9 < p.start_s:
            return None
        del self.planned[fid]
        return p
