"""Strike plans: what the search and adaptation hand to the behaviour.

``plan_strike`` is the whole offline-able pipeline for one order: choose a clip for
the order and the target, then fit it to the character. The current planner picks
the annotated clip of the order whose strike point at contact is nearest the
target (a brute-force stand-in for the paper's search) and replays it on the
character without constraint solving; the search and adaptation modules replace
both steps.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from server.behaviour.clips import ClipLibrary, anchored, on_character
from server.motion import kinematics
from server.motion.characters import Character
from server.motion.motion import Motion

BLEND_IN_S = 0.15


@dataclass(frozen=True, eq=False)
class StrikePlan:
    """An adapted strike, ready to play.

    motion: on the character's skeleton, in the fighter's root frame at the moment
    the strike starts (root over the origin, facing +Z). target_root_m: ``(3,)`` the
    frozen target in that frame. contact_frame indexes ``motion``.
    """

    order: str
    clip: str
    motion: Motion
    contact_frame: int
    effector_joint: str
    target_root_m: NDArray[np.float64]
    predicted_error_m: float
    reachable: bool
    search_ms: float
    adapt_ms: float
    blend_in_s: float = BLEND_IN_S


def _contact_point(motion: Motion, frame: int, joint: str) -> NDArray[np.float64]:
    skel = motion.skeleton
    _, gpos = kinematics.forward(skel, motion.lrot[frame], motion.lpos_m[frame])
    return np.asarray(gpos[skel.index(joint)])


def plan_strike(
    library: ClipLibrary, order: str, target_root_m: NDArray[np.float64], character: Character
) -> StrikePlan:
    """Choose and fit a strike for ``order`` at ``target_root_m`` (fighter root frame, m)."""
    t0 = time.perf_counter()
    joint = character.strike_joint(order)
    best: tuple[float, str, Motion, int] | None = None
    for entry in library.strikes(order):
        if entry.contact_frame is None:
            continue
        motion = on_character(anchored(entry.motion), library.actor, character)
        err = float(
            np.linalg.norm(_contact_point(motion, entry.contact_frame, joint) - target_root_m)
        )
        if best is None or err < best[0]:
            best = (err, entry.name, motion, entry.contact_frame)
    if best is None:
        raise ValueError(f"the motion library has no annotated clip for {order}")
    t1 = time.perf_counter()
    err, name, motion, contact = best
    return StrikePlan(
        order,
        name,
        motion,
        contact,
        joint,
        np.asarray(target_root_m, dtype=np.float64),
        err,
        err < 0.01,
        (t1 - t0) * 1e3,
        0.0,
    )
