"""Defences recognised from the motion: blocks, slips and ducks.

``annotate`` asks this module after the kick test (two kicks' arm swings would pass the
block test) and before the punch test, so a block's fast-rising fist is not taken for a
punch. Lengths are in actor heights (``H``), reach in arm lengths; a fist's "guard" is
its place at the clip's first frame (takes start in guard). The ranges are measured on
``../shared/mocap`` (accad-male2, accad-male2-more, bandai-namco-1), where the blocks are
ACCAD E11-E18, the slip E20 (DodgeRight) and the ducks E21-E22.

- **Strikes first.** No defence if the fastest fist (peak speed in the pelvis frame,
  as ``annotate`` measures it) reaches out like a straight punch, its horizontal
  distance from its shoulder growing by ``REACH_OUT`` arm lengths (straight punches
  0.35-0.64; hooks and uppercuts 0.12-0.32; blocks at most 0.21), or moves as fast as a
  hook or an uppercut, ``HOOK_SPEED`` (hooks and uppercuts 4.0-4.8 H/s, blocks 1.5-3.4).
- **duck:** the head dips ``DUCK_DROP`` below where it was before and comes back up
  (ducks 0.18-0.23 H; a Bandai punch 0.14, every other clip at most 0.11) while the hips
  dip ``DUCK_KNEES``, the knees bending (ducks 0.11 H). The captured ducks step 0.36 H
  as they duck, so the feet may move. Zone head, no side; cover frame: the lowest head.
- **slip:** both ankles stay within ``FEET_STILL`` of their start (the slip 0.01 H,
  blocks 0.01-0.68 H) while the head, over the feet, moves sideways by ``SLIP_SHIFT``
  and more than forward or back (the slip 0.17 H, the other clips with planted feet at
  most 0.02), and comes back within ``RETURN`` of that. Side: where the head goes in
  the stance frame (``annotate.stance_forward``); cover frame: its farthest.
- **block:** the hips end within ``STAY`` of their start (not a step: blocks 0.01-0.06
  H) and the fastest fist (``BLOCK_SPEED``: blocks 1.5-3.4 H/s; standing, getting
  ready, bouncing and turning in place at most 1.0) is held: relative to the chest it
  stays ``BLOCK_SHIFT`` off its guard for ``HOLD_S`` (blocks 0.24-0.38 H) and comes back
  within ``RETURN`` of that (blocks 0.03-0.31 of it; getting ready from standing, 0.96,
  never does). The place relative to the chest is in world axes, so a forearm that the
  trunk's turn sweeps across counts: E16's arm keeps its shape. Zone head if the hold
  raises the fist by ``RAISE`` (high blocks 0.23-0.36 H, the others at most 0.06), else
  trunk. Two-arm, side and fist None, if the other fist makes the same rise or drop, at
  least ``TWO_ARM`` of it (two-arm blocks 0.53-0.66, one-arm at most 0.25). Cover
  frame: the fist's arrival, the first frame of its approach within ``IN_PLACE`` of
  where it is held (its mean place over the hold).

Pure: arrays in, a ``Defence`` or None out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion.joint_map import SIDES, JointMap

Array = NDArray[np.float64]
KINDS = ("block", "slip", "duck")
ZONES = ("head", "trunk")

REACH_OUT = 0.3  # arm lengths
HOOK_SPEED = 3.8  # H/s
DUCK_DROP = 0.15  # H
DUCK_KNEES = 0.06  # H
FEET_STILL = 0.05  # H
SLIP_SHIFT = 0.1  # H
STAY = 0.25  # H, as annotate.STEP_TRAVEL
BLOCK_SPEED = 1.2  # H/s
BLOCK_SHIFT = 0.15  # H
HOLD_S = 0.25
RETURN = 0.5  # of the held shift
RAISE = 0.15  # H
TWO_ARM = 0.4  # of the blocking fist's vertical move
IN_PLACE = 0.05  # H from the held place


@dataclass(frozen=True)
class Body:
    """What the recognisers read: grounded positions ``(F, J, 3)`` metres, the actor's
    height, the frame time, each fist's speed ``(F, 2)`` (left, right) in H/s and the
    fighter's left at frame 0 ``(3,)``, a horizontal unit vector (the stance frame's)."""

    positions: Array
    jm: JointMap
    height_m: float
    dt_s: float
    fist_speed: Array
    left: Array

    def at(self, role: str) -> Array:
        """``(F, 3)`` one role's path in actor heights."""
        return self.positions[:, self.jm[role]] / self.height_m

    @property
    def fastest(self) -> int:
        """0 (left) or 1 (right): the fist with the higher peak speed."""
        return int(np.argmax(self.fist_speed.max(axis=0)))


@dataclass(frozen=True)
class Defence:
    """A recognised defence: ``fist`` is the blocking arm's fist role (None: not a block,
    or a two-arm block); ``cover_frame`` indexes the clip; ``margin`` in [0, 1]."""

    defence: str
    zone: str
    side: str | None
    fist: str | None
    cover_frame: int
    margin: float
    note: str


def _margin(value: float, threshold: float) -> float:
    return float(np.clip(value / threshold - 1.0, 0.0, 1.0))


def horizontal(v: Array) -> Array:
    """``(...)`` lengths of the horizontal (X, Z) parts of vectors ``(..., 3)``."""
    return np.linalg.norm(v[..., [0, 2]], axis=-1)


def reach_out(b: Body, k: int) -> float:
    """Arm lengths by which fist ``k``'s horizontal distance from its shoulder grows."""
    side = SIDES[k]
    shoulder, elbow, fist = (b.at(f"{r}_{side}") for r in ("shoulder", "elbow", "fist"))
    arm = float(np.median(np.linalg.norm(elbow - shoulder, axis=-1)))
    arm += float(np.median(np.linalg.norm(b.at(f"wrist_{side}") - elbow, axis=-1)))
    reach = horizontal(fist - shoulder) / arm
    return float(reach.max() - reach[0])


def striking(b: Body) -> bool:
    """Whether the fastest fist strikes (reaches out, or moves as fast as a hook)."""
    k = b.fastest
    return reach_out(b, k) >= REACH_OUT or float(b.fist_speed[:, k].max()) >= HOOK_SPEED


def valley(y: Array) -> tuple[float, int]:
    """Deepest dip of ``y`` ``(F,)`` below the lower of its highest values before and
    after, and its frame (a dip must come back up)."""
    before = np.maximum.accumulate(y)
    after = np.maximum.accumulate(y[::-1])[::-1]
    depth = np.minimum(before, after) - y
    return float(depth.max()), int(np.argmax(depth))


def duck(b: Body) -> Defence | None:
    """The head and the hips dip and come back (module docstring), or None."""
    drop, frame = valley(b.at("head")[:, 1])
    knees, _ = valley(b.at("hips")[:, 1])
    if drop < DUCK_DROP or knees < DUCK_KNEES:
        return None
    margin = min(_margin(drop, DUCK_DROP), _margin(knees, DUCK_KNEES))
    note = f"duck: the head dips {drop:.2f} x height, the hips {knees:.2f}"
    return Defence("duck", "head", None, None, frame, margin, note)


def head_shift(b: Body) -> tuple[float, float, float, int]:
    """The head's farthest move over the midpoint of the ankles (H): its sideways part
    (+ to the left), the rest, what remains of it at the last frame, and its frame."""
    feet = b.positions[:, b.jm.sided("ankle")].mean(axis=1) / b.height_m
    over = (b.at("head") - feet) * np.array([1.0, 0.0, 1.0])
    move = over - over[0]
    frame = int(np.argmax(horizontal(move)))
    lateral = float(move[frame] @ b.left)
    rest = float(np.linalg.norm(move[frame] - lateral * b.left))
    return lateral, rest, float(np.linalg.norm(move[-1])), frame


def slip(b: Body) -> Defence | None:
    """The head moves sideways over planted feet and back (module docstring), or None."""
    ankles = b.positions[:, b.jm.sided("ankle")] / b.height_m
    lateral, rest, back, frame = head_shift(b)
    if float(horizontal(ankles - ankles[0]).max()) > FEET_STILL or back > RETURN * abs(lateral):
        return None
    if abs(lateral) < max(SLIP_SHIFT, rest):  # a lean back or forward is no slip
        return None
    side = "left" if lateral > 0 else "right"
    note = f"slip {side}: the head moves {abs(lateral):.2f} x height sideways, feet planted"
    return Defence("slip", "head", side, None, frame, _margin(abs(lateral), SLIP_SHIFT), note)


def held(shift: Array, frames: int) -> tuple[float, int]:
    """The largest shift ``(F,)`` kept for ``frames`` frames and the first of them."""
    n = len(shift) - frames + 1
    if n < 1:
        return 0.0, 0
    kept = np.lib.stride_tricks.sliding_window_view(shift, frames).min(axis=1)
    start = int(np.argmax(kept))
    return float(kept[start]), start


def arrival(path: Array, start: int, frames: int) -> int:
    """The first frame of the run through ``start`` in which ``path`` ``(F, 3)`` is within
    ``IN_PLACE`` of its mean over ``frames`` frames from ``start`` (its held place)."""
    place = path[start : start + frames].mean(axis=0)
    near = np.linalg.norm(path - place, axis=-1) <= IN_PLACE
    first = start
    while first > 0 and near[first - 1]:
        first -= 1
    return first


def fist_moves(b: Body) -> Array:
    """``(F, 2, 3)`` each fist's move from its guard relative to the chest, world axes, H."""
    rel = b.positions[:, b.jm.sided("fist")] - b.positions[:, None, b.jm["chest"]]
    return (rel - rel[0]) / b.height_m


def zone_and_side(rise: Array, k: int) -> tuple[str, str | None]:
    """A block's zone and side from each fist's mean rise over the hold ``(2,)`` (H): head
    if the blocking fist ``k`` rose; no side if the other made the same rise or drop."""
    zone = "head" if rise[k] >= RAISE else "trunk"
    both = abs(rise[k]) >= RAISE and rise[1 - k] * np.sign(rise[k]) >= TWO_ARM * abs(rise[k])
    return zone, None if both else SIDES[k]


def block(b: Body) -> Defence | None:
    """The fastest fist held off its guard and brought back (module docstring), or None."""
    k, hips = b.fastest, b.at("hips")
    speed = float(b.fist_speed[:, k].max())
    if horizontal(hips[-1] - hips[0]) >= STAY or speed < BLOCK_SPEED:
        return None
    move, frames = fist_moves(b), max(1, round(HOLD_S / b.dt_s))
    shift, start = held(np.linalg.norm(move[:, k], axis=-1), frames)
    if shift < BLOCK_SHIFT or np.linalg.norm(move[-1, k]) > RETURN * shift:
        return None
    rise = move[start : start + frames, :, 1].mean(axis=0)
    zone, side = zone_and_side(rise, k)
    arms = f"{side} arm" if side else "both arms"
    note = f"block, {arms}, {zone}: fist held {shift:.2f} x height off guard, rise {rise[k]:+.2f}"
    margin = min(_margin(shift, BLOCK_SHIFT), _margin(speed, BLOCK_SPEED))
    cover = arrival(move[:, k], start, frames)
    return Defence("block", zone, side, side and f"fist_{side}", cover, margin, note)


def recognise(b: Body) -> Defence | None:
    """The defence a clip shows, or None (a strike, or no defence)."""
    if striking(b):
        return None
    return duck(b) or slip(b) or block(b)
