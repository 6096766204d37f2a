"""Issue 11's figures of one produced strike: its motion, and what a motion alone cannot say.

``figures`` measures any motion. A strike is also judged on its support foot while the
pipeline holds it (``contacts.held_skating_m`` over the held runs: a step the capture
takes on that foot is a step) and on its hit (the strike point's distance to the target
at the contact frame, infinite when the target was out of reach). ``values`` gives them
under the names of ``targets.BOUNDS``, so ``targets.misses`` judges a strike as one
mapping; `sparring strike`, the live planner's fallback and `make bench` all measure
through here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import kinematics
from sparring.server.motion.motion import Motion
from sparring.server.quality import contacts, figures, targets
from sparring.server.quality.roles import Roles

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Facts:
    """What judging a strike needs beside its motion.

    Attributes:
        support: the support foot (0 left, 1 right: ``Roles.feet`` row).
        held: ``(F,)`` the frames the pipeline holds the support foot in.
        effector: the strike joint's index; contact_frame: the frame of impact.
        target_m: ``(3,)`` the target, in the motion's frame, metres.
        reachable: whether the target was in reach (else the hit is not a figure).
    """

    support: int
    held: NDArray[np.bool_]
    effector: int
    contact_frame: int
    target_m: Array
    reachable: bool

    def __post_init__(self) -> None:
        if self.held.ndim != 1:
            raise ValueError(f"held must be (F,), got {self.held.shape}")
        if np.shape(self.target_m) != (3,):
            raise ValueError(f"target_m must be (3,), got {np.shape(self.target_m)}")


def values(motion: Motion, roles: Roles, facts: Facts) -> tuple[dict[str, float], figures.Quality]:
    """The strike's figures under ``targets.BOUNDS``' names, and the motion's ``Quality``."""
    n = motion.lrot.shape[0]
    if facts.held.shape[0] != n or not 0 <= facts.contact_frame < n:
        raise ValueError(
            f"facts for {facts.held.shape[0]} frames, contact {facts.contact_frame}; "
            f"the motion has {n}"
        )
    grot, gpos = kinematics.forward(motion.skeleton, motion.lrot, motion.lpos_m)
    q = figures.measure(motion.skeleton, grot, gpos, motion.frame_time_s, roles)
    hit = gpos[facts.contact_frame, facts.effector] - facts.target_m
    return targets.values_of(q) | {
        "support_skating_m": contacts.held_skating_m(
            gpos[:, roles.feet[facts.support]], facts.held
        ),
        "hit_m": float(np.linalg.norm(hit)) if facts.reachable else float("inf"),
    }, q


def misses(figures_of: dict[str, float], reachable: bool) -> list[str]:
    """``targets.misses``, but an out-of-reach strike is not judged on its hit: it is
    called unreachable, which is its reason."""
    judged = figures_of if reachable else {k: v for k, v in figures_of.items() if k != "hit_m"}
    return targets.misses(judged)
