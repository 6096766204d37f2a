"""One strike adapted onto one or many characters: scale, plant the feet, hit the target.

This is the paper's motion-adaptation module end to end for a clip the search
picked (already turned and moved into the fighter's root frame, on the actor):
encode once, decode onto the character(s) with the feet planned from the contacts,
then solve frame by frame towards p(t) + d(t), d interpolated from 0 at the start
of the strike (for kicks: when the kicking foot leaves the floor) to X - M(t_c) at
contact and back to 0 by the end (kicks: before the foot's landing eases in).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.adapt import blend
from sparring.server.adapt import body as bd
from sparring.server.adapt import decode as dc
from sparring.server.adapt import feet as ft
from sparring.server.adapt import solve as sv
from sparring.server.adapt.body import Body
from sparring.server.adapt.representation import Rep

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Strike:
    """An adapted strike, leading axes = the bodies' (characters), then frames.

    Attributes:
        lrot, lpos_m: ``(..., F, J, 4)``, ``(..., F, J, 3)`` local transforms for a BVH.
        gpos_m: ``(..., F, J, 3)`` world joint positions.
        effector: strike joint index; contact_frame: the contact frame.
        residual_m: ``(...)`` strike point to target at contact; reachable: ``(...)``.
        parts: ``(..., F)`` body parts the solver used per frame (0 = not solved).
        window: (first, last) frame the displacement d(t) is non-zero on.
        planted: ``(F, 2)`` the contacts the feet were planted from: the capture's, with
            the support foot held over ``window`` but for the capture's own steps on it.
    """

    lrot: Array
    lpos_m: Array
    gpos_m: Array
    effector: int
    contact_frame: int
    residual_m: Array
    reachable: NDArray[np.bool_]
    parts: NDArray[np.int64]
    window: tuple[int, int]
    planted: NDArray[np.bool_]

    def held_support(self, support: int) -> NDArray[np.bool_]:
        """``(F,)`` the frames the ``support`` foot is held in: ``planted`` over d(t)'s
        window (a step the capture takes on it is not held)."""
        first, last = self.window
        held = np.zeros(self.planted.shape[0], bool)
        held[first : last + 1] = self.planted[first : last + 1, support]
        return held


def window(order: str, planted: NDArray[np.bool_], contact: int) -> tuple[int, int]:
    """First and last frame of d(t): a kick's, from its foot's lift-off to
    ``feet.RAMP_FRAMES`` before it lands (where the foot's plant starts easing in, so
    d(t) never pushes a landing foot into the floor or away from its plant), and at
    least one frame past contact."""
    n = planted.shape[0]
    if not order.startswith("kick"):
        return 0, n - 1
    foot = planted[:, 0 if order.endswith("left") else 1]
    before = np.flatnonzero(foot[:contact])
    after = np.flatnonzero(foot[contact:])
    start = int(before[-1]) if before.size else 0
    if not after.size:
        return start, n - 1
    landing = contact + int(after[0])
    return start, min(max(landing - ft.RAMP_FRAMES, contact + 1), max(landing, contact))


#: What of a clip plays after its contact: at least this long (s), or twice the strike's
#: approach, whichever is longer; the guard takes over after it. A take holding several
#: strikes (Bandai's punch takes run 5 s of shuffling combinations) ends with the strike
#: it was chosen for instead of playing the rest.
RECOVERY_MIN_S = 0.6


#: At least this long from a strike's first frame to contact: the blend from the current
#: pose needs the time (a kick begun 2 frames before contact whips its foot at 23 m/s).
MIN_LEAD_S = 0.25


def strike_begin(
    planted: NDArray[np.bool_], support: int, start: int, contact: int, dt_s: float
) -> int:
    """The clip frame a strike plays from: the first at or after the search's ``start``
    with the ``support`` foot planted (``planted`` ``(F, 2)``: the capture's contacts), so
    the strike starts standing where the fighter stands; never later than ``MIN_LEAD_S``
    before ``contact``, nor before the clip."""
    _, begin = blend.sync(np.ones((2, 2), bool), 0, planted, support, start, min_hold=1)
    begin = start if begin < 0 or begin >= contact else begin
    return max(0, min(begin, contact - round(MIN_LEAD_S / dt_s)))


def strike_end(n_frames: int, begin: int, contact: int, dt_s: float) -> int:
    """End (exclusive) of the frames a strike plays from a clip started at ``begin``."""
    after = max(round(RECOVERY_MIN_S / dt_s), 2 * (contact - begin))
    return min(n_frames, contact + after + 1)


def plan_feet(
    rep: Rep, body: Body, planted: NDArray[np.bool_], start_feet_m: Array | None = None
) -> dc.FootTargets:
    """Foot targets of a clip on ``body`` (see ``feet.plan``)."""
    free = dc.decode(rep, body).gpos_m
    return plan_on(free, body, planted, start_feet_m)


def plan_on(
    free_m: Array, body: Body, planted: NDArray[np.bool_], start_feet_m: Array | None = None
) -> dc.FootTargets:
    """``feet.plan`` from free decoded joints ``(..., F, J, 3)``: balls, heels and pivots."""
    heels, on_heel = free_m[..., bd.FEET, :], ft.heel_pivots(free_m, body)
    return ft.plan(ft.toe_bases(free_m), planted, start_feet_m, heel_m=heels, on_heel=on_heel)


def support_side(
    order: str,
    planted: NDArray[np.bool_],
    first: int,
    last: int,
    annotated: int | None = None,
) -> int:
    """The support foot (0 left, 1 right): a kick's other foot; for a punch, the clip's
    annotated support foot (``annotated``, see ``side_of``) when it has one, else the
    foot planted longest during the strike (the first on a tie)."""
    if order.startswith("kick"):
        return 1 if order.endswith("left") else 0
    if annotated is not None:
        return int(annotated)
    return int(np.argmax(planted[first : last + 1].sum(axis=0)))


_SIDES = {"Left": 0, "Right": 1}


def side_of(joint: str | None) -> int | None:
    """0 for a left foot joint (``LeftToeBase``, ``LeftFoot``...), 1 for a right one,
    None for None (ValueError for a name with neither side)."""
    if joint is None:
        return None
    for prefix, side in _SIDES.items():
        if joint.startswith(prefix):
            return side
    raise ValueError(f"support joint {joint!r} is neither Left... nor Right...")


def adapt(
    rep: Rep,
    planted: NDArray[np.bool_],
    body: Body,
    order: str,
    target_m: Array,
    contact: int,
    start_feet_m: Array | None = None,
    support: int | None = None,
) -> Strike:
    """Adapt a clip (``rep`` ``(F,)``, contacts ``(F, 2)``) onto ``body`` so the
    strike of ``order`` hits
    ``target_m`` (``(3,)`` or ``(*B, 3)``, root frame) at frame ``contact``; ``body``
    of shape ``()`` or ``(C,)`` (C characters). ``support`` (0 left, 1 right; default
    from ``support_side``) is held planted from the first to the last solved frame, but
    for the capture's own steps on it (``feet.hold_support``)."""
    body = body.per_character(1) if body.shape else body
    first, last = window(order, planted, contact)
    support = support_side(order, planted, first, last) if support is None else support
    free_m = dc.decode(rep, body).gpos_m
    # The support foot holds for the whole strike, unless the capture steps on it.
    planted = ft.hold_support(planted, ft.toe_bases(free_m), support, first, last)
    posed = dc.decode(rep, body, plan_on(free_m, body, planted, start_feet_m))
    c = sv.chain(order)
    w = sv.displacement_weights(rep.shape[0], first, contact, last)
    eff = posed.gpos_m[..., c.effector, :]
    d_c = np.asarray(target_m, dtype=np.float64)[..., None, :] - eff[..., contact : contact + 1, :]
    active = np.flatnonzero(w > 0.0)
    at = int(np.searchsorted(active, contact))
    solved = sv.solve(
        posed.take(active), body, order, eff[..., active, :] + w[active, None] * d_c,
        phase=w[active], at=at,
    )  # fmt: skip
    g, r, s = posed.gpos_m, posed.rot_m, posed.swivel  # decode's own arrays: not shared
    g[..., active, :, :], r[..., active, :, :, :] = solved.posed.gpos_m, solved.posed.rot_m
    s[..., active, :, :] = solved.posed.swivel
    out = dc.Posed(g, r, s)
    parts = np.zeros(g.shape[:-2], dtype=np.int64)
    parts[..., active] = solved.parts
    lrot, lpos = dc.local(out, body)
    res = np.linalg.norm(g[..., contact, c.effector, :] - np.asarray(target_m), axis=-1)
    reached = res < sv.REACHED_M
    return Strike(lrot, lpos, g, c.effector, contact, res, reached, parts, (first, last), planted)
