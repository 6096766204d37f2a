"""The fighter fights on its own: when and how it strikes (autonomous mode).

Rules, per fighter, judged each tick it stands in its guard with no strike coming:

- Tempo: after each attack the next waits a seeded draw in [1, 1.5] x the level's
  ``interval_s``; a combination (the level's ``combo`` share, drawn as an attack is
  made) follows the strike the moment it ends, with the other limb.
- Openings: the user's guard is down when a tracked hand is more than ``GUARD_DROP_M``
  under the head (``opening``). Once the wait is over the fighter strikes at an opening
  at once, aiming the side the lowered hand no longer covers; without one it waits up to
  the level's ``patience_s`` more, then strikes anyway (no tracked hands: no openings).
- How: a punch, or a kick with the level's ``kick`` share; the side of the opening, else
  a seeded draw.

The supervisor's orders and pause (autonomy off) always win: an autonomous order goes
through the same rules as a supervisor's (``World.order``) and is refused the same way.
Pure and seeded: the draws happen in the order of the decisions, so a session replays.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

GUARD_DROP_M = 0.3


@dataclass(frozen=True)
class Aggression:
    interval_s: float  # the least time between two attacks (before the draw)
    patience_s: float  # how long it waits for an opening once it may attack
    combo: float  # share of attacks followed at once by a second strike
    kick: float  # share of kicks


AGGRESSION = {
    1: Aggression(5.0, 3.0, 0.0, 0.1),
    2: Aggression(3.8, 2.5, 0.1, 0.15),
    3: Aggression(2.8, 2.0, 0.2, 0.2),
    4: Aggression(2.0, 1.5, 0.35, 0.25),
    5: Aggression(1.4, 1.0, 0.5, 0.3),
}


def opening(
    head_m: NDArray[np.float64] | None, hands_m: dict[str, NDArray[np.float64]]
) -> str | None:
    """The side the user leaves open ("left" or "right", the fighter's own side it strikes
    with), or None. ``hands_m``: tracked hands by name (``hand_left``, ``hand_right``)."""
    if head_m is None:
        return None
    low = [n for n, p in sorted(hands_m.items()) if head_m[1] - p[1] > GUARD_DROP_M]
    if not low:
        return None
    # The user's left hand faces the fighter's right: strike there with the right limb.
    return "right" if low[0] == "hand_left" else "left"


@dataclass
class _Mind:
    next_s: float
    follow: str | None = None  # a combination's second strike, once the first ends
    last_side: str = "right"


@dataclass
class Autonomy:
    """Decides the fighters' attacks (``decide``), each with its own wait and follow-up."""

    level: int
    seed: int = 0
    minds: dict[int, _Mind] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.level not in AGGRESSION:
            raise ValueError(f"difficulty must be one of {sorted(AGGRESSION)}, got {self.level}")
        self._rng = np.random.default_rng(self.seed)
        self.style = AGGRESSION[self.level]

    def start(self, fid: int, now_s: float) -> None:
        """Autonomy begins (or resumes) for a fighter: a full wait first."""
        self.minds[fid] = _Mind(now_s + self._wait())

    def _wait(self) -> float:
        return self.style.interval_s * float(self._rng.uniform(1.0, 1.5))

    def decide(self, fid: int, now_s: float, open_side: str | None) -> tuple[str, str] | None:
        """(order, why) to strike now, or None; ``open_side`` from ``opening``."""
        mind = self.minds.get(fid)
        if mind is None:
            self.start(fid, now_s)
            return None
        if mind.follow is not None:
            order, mind.follow = mind.follow, None
            return self._made(mind, order, now_s, combo=False), "combination"
        if now_s < mind.next_s:
            return None
        if open_side is None and now_s < mind.next_s + self.style.patience_s:
            return None
        side = open_side or ("left" if self._rng.random() < 0.5 else "right")
        kind = "kick" if self._rng.random() < self.style.kick else "punch"
        why = "opening" if open_side else "tempo"
        return self._made(mind, f"{kind}-{side}", now_s, combo=True), why

    def _made(self, mind: _Mind, order: str, now_s: float, combo: bool) -> str:
        mind.next_s = now_s + self._wait()
        mind.last_side = order.split("-")[1]
        if combo and self._rng.random() < self.style.combo:
            other = "left" if mind.last_side == "right" else "right"
            mind.follow = f"punch-{other}"
        return order
