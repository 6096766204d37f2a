"""Steps of any length: how far a forward or backward step goes, and how it follows a user
who keeps walking.

The library's steps are clips of fixed length (the built-in ones 0.3 m on the actor). A
step is stretched to bring the user back to the middle of the striking band (the root's
floor path ``stretch`` times the clip's; the footing holds planted feet and carries the
swinging one as far, ``adapt.footing``), and re-stretched while it runs as the user walks
on, never so as to straighten a planted leg (``room``). A step whose feet are both down
late in its clip gives way to the next (``CHAIN_AT``), and a strike's recovery to a step
after a user who moved off (``STEP_OUT_AFTER_S``). Pure arrays; time is passed in.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sparring.server.behaviour.playing import Playing
from sparring.server.motion import kinematics, legs
from sparring.server.motion.motion import Motion

Array = NDArray[np.float64]
#: A forward or backward step is stretched to the length wanted, within these shares of
#: its clip's; while it runs after a user still walking, its stretch changes at most this fast.
STRETCH = (0.5, 1.5)
RESTRETCH_PER_S = 1.0
RESTRETCH_UNTIL = 0.7  # ... and only in the first 70 % of the step, before its feet land
REACH_LIMIT = 0.95  # ... nor so as to straighten a planted foot's leg further than this
#: A strike's recovery is cut short by a step once its contact is this far behind and both
#: its feet are down, if the user has moved out of reach meanwhile (``Fighter._step_out``):
#: waiting it out was most of the time the user spent out of the band (5-9 % of a minute
#: against 1-3 % for everything else).
STEP_OUT_AFTER_S = 0.25
STEP_OUT_HIPS = 0.85  # ... and its hips are at least this share of the guard's height up
#: A step with both feet down this far through its clip gives way to the next one when the
#: user is still out of reach: the rest only settles the hips over the feet (15 % of the way).
CHAIN_AT = 0.7


def stretch_for(p: Playing, length_m: float | None) -> float | None:
    """The stretch that makes the step ``p`` go ``length_m`` (None: not stretched)."""
    travel_m = float(np.linalg.norm(p.travel_m()[[0, 2]]))
    if length_m is None or travel_m < 1e-3:
        return None
    return min(max(length_m / travel_m, STRETCH[0]), STRETCH[1])


def restretched(p: Playing, head_m: Array, mid_m: float, change: float,
                room: tuple[float, float]) -> float:  # fmt: skip
    """The stretch that has the running step ``p`` end with the user's head ``head_m``
    ``(3,)`` at ``mid_m`` from it, changed by at most ``change`` and only in the ways
    ``room`` allows (shorter, longer: 1 or 0)."""
    assert p.stretch is not None
    to_user = (np.asarray(head_m, dtype=np.float64) - p.end_m()) * [1.0, 0.0, 1.0]
    distance, travel = float(np.linalg.norm(to_user)), p.travel_m()
    length = float(np.linalg.norm(travel))
    if distance < 1e-6 or length < 1e-3:
        return p.stretch
    want = p.stretch + (distance - mid_m) * float(np.dot(travel, to_user)) / (length**2 * distance)
    low, high = max(p.stretch - change * room[0], STRETCH[0]), p.stretch + change * room[1]
    return min(max(want, low), high, STRETCH[1])


def room(planted: Array, reach: Array, legs_m: Array, travel_m: Array) -> tuple[float, float]:
    """Whether a step going along ``travel_m`` ``(3,)`` may be shortened and lengthened (1)
    or not (0): not in the way that carries the hips further from a planted foot whose leg
    is nearly straight (``reach`` ``(2,)`` over ``REACH_LIMIT``; ``legs_m`` ``(2, 4, 3)``
    hip, knee, ankle, ball), which would drag it (a held foot slid 1 cm so)."""
    low = high = 1.0
    for side in range(2):
        if planted[side] and reach[side] > REACH_LIMIT:
            behind = float(np.dot(legs_m[side, 3] - legs_m[side, 0], travel_m)) < 0.0
            high, low = (0.0, low) if behind else (high, 0.0)
    return low, high


def chains(p: Playing, now_s: float, planted: Array) -> bool:
    """Whether the running step is far enough through, both feet down, for a next one."""
    return p.kind == "step" and p.t(now_s) >= CHAIN_AT * p.motion.duration_s and bool(
        planted.all()
    )


def may_step_out(p: Playing, now_s: float, planted: Array, hips_m: float, guard: Motion) -> bool:
    """Whether a strike's recovery may give way to a step now: past contact by
    ``STEP_OUT_AFTER_S``, both feet down, the hips ``hips_m`` up at least ``STEP_OUT_HIPS``
    of the guard's (from a lunge or a fall, a captured push kick's, the recovery plays)."""
    if p.kind != "strike" or not p.contact_done or p.plan is None:
        return False
    since_s = p.t(now_s) - p.plan.contact_frame * p.motion.frame_time_s
    standing = hips_m >= STEP_OUT_HIPS * float(guard.root_pos_m[0, 1])
    return since_s >= STEP_OUT_AFTER_S and bool(planted.all()) and standing


def stance_offset(guard: Motion) -> Array:
    """``(3,)`` the guard's root from the middle of its balls of the feet, in its frame."""
    skel = guard.skeleton
    rest = kinematics.pose_positions(skel, guard.root_pos_m[0], guard.lrot[0])
    return np.asarray(guard.root_pos_m[0] - rest[legs.leg_joints(skel)[:, 3]].mean(axis=0))
