"""Foot contacts and skating, from joint positions alone.

The rule, per foot point (ankle for the heel, ball of the foot), every frame at once: a
point is in contact while it is low (below its standing height, see
``roles.standing_feet_m``, plus ``CONTACT_HEIGHT_M``) and slow (horizontal speed below
``CONTACT_SPEED_M_S``, central differences); a contact is a run of such frames.
Speed is part of the rule because captured feet shuffle along the floor between
stances (ACCAD's advances keep the ankle within 2 cm of its standing height): a
foot moving faster than 1 cm per frame at 30 Hz is stepping, not standing. So this
figure does not see a planted foot that glides faster than that; a strike's support
foot is measured over the runs the pipeline holds it in separately
(``adapt.commands.support_skating_m``), and pops show in the speeds.

A foot is in contact while any of its points is (``detect``). Skating of a
contact: the foot's horizontal path over the run, each frame's step that of its
stillest point in contact, so a foot turning on its ball or heel (a pivot) or landing
heel first does not count as sliding, and a foot whose points in contact all travel
does. A foot's skating: the largest over its contacts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
CONTACT_HEIGHT_M = 0.02
CONTACT_SPEED_M_S = 0.3


@dataclass(frozen=True, eq=False)
class Contacts:
    """Contacts of ``P`` feet (or foot points taken one by one).

    Attributes:
        in_contact: ``(F, P)`` whether each foot is in a contact at each frame.
        skating_m: ``(P,)`` largest horizontal travel during one contact (0 if none).
        count: ``(P,)`` number of contacts.
        per_contact_m: ``(sum(count),)`` each contact's horizontal travel, foot by foot.
    """

    in_contact: NDArray[np.bool_]
    skating_m: Array
    count: NDArray[np.int64]
    per_contact_m: Array


def horizontal_speed(points_m: Array, dt_s: float) -> Array:
    """``(F, ...)`` horizontal speed of ``(F, ..., 3)`` points, central differences, m/s."""
    if points_m.shape[0] < 2:
        return np.zeros(points_m.shape[:-1])
    v = np.gradient(points_m[..., [0, 2]], dt_s, axis=0)
    return np.asarray(np.linalg.norm(v, axis=-1))


def steps_m(points_m: Array) -> Array:
    """``(F - 1, ...)`` horizontal distance each point moves from one frame to the next."""
    return np.asarray(np.linalg.norm(np.diff(points_m[..., [0, 2]], axis=0), axis=-1))


def _run_ids(flags: NDArray[np.bool_]) -> NDArray[np.int64]:
    """``(F, P)`` 1-based index of the run of true flags each frame is in (0 outside)."""
    prev = np.vstack((np.zeros((1, flags.shape[1]), bool), flags[:-1]))
    ids = np.cumsum(flags & ~prev, axis=0)
    return np.where(flags, ids, 0)


def _per_run(ids: NDArray[np.int64], values: Array) -> Array:
    """``(P, R + 1)`` sums of ``values`` ``(F, P)`` per column and run id."""
    n_runs = int(ids.max(initial=0)) + 1
    key = ids + n_runs * np.arange(ids.shape[1])[None, :]
    sums = np.bincount(key.ravel(), values.ravel(), minlength=n_runs * ids.shape[1])
    return np.asarray(sums, dtype=np.float64).reshape(ids.shape[1], n_runs)


def detect(
    points_m: Array,
    standing_m: Array,
    dt_s: float,
    height_m: float = CONTACT_HEIGHT_M,
    speed_m_s: float = CONTACT_SPEED_M_S,
) -> Contacts:
    """Contacts of ``N`` feet, from ``(F, N, K, 3)`` points of each (heel, ball) whose
    standing heights are ``(N, K)``: a foot is in contact while any of its points is.
    From one frame to the next within a contact, the foot moves as its stillest point in
    contact at both frames (any point if none is), and a contact skates by the sum.

    A foot pivoting on its ball (or rocking on its heel) turns about a still point and
    does not slide: the heel of a boxer's rear foot swinging out in a hook travels 5-10 cm
    low and slow, under the ball that holds the floor. Nor does a foot landing heel first
    slide while its ball comes down; a foot whose points in contact all move does."""
    f, n = points_m.shape[:2]
    low = points_m[..., 1] < np.asarray(standing_m) + height_m
    point = low & (horizontal_speed(points_m, dt_s) < speed_m_s)  # (F, N, K)
    ids = _run_ids(np.asarray(point.any(axis=-1)))  # (F, N)
    steps = steps_m(points_m)  # (F - 1, N, K)
    held = np.where(point[1:] & point[:-1], steps, np.inf).min(axis=-1)
    step = np.zeros((f, n))
    step[:-1] = np.where(np.isfinite(held), held, steps.min(axis=-1))
    step[:-1] *= (ids[1:] == ids[:-1]) & (ids[1:] > 0)  # both frames in one run
    travel = _per_run(ids, step)[:, 1:]  # (N, R)
    count = ids.max(axis=0, initial=0)
    real = np.arange(travel.shape[1])[None, :] < count[:, None]  # the runs each foot had
    return Contacts(ids > 0, travel.max(axis=1, initial=0.0), count, travel[real])


def held_skating_m(points_m: Array, held: NDArray[np.bool_]) -> float:
    """The worst horizontal travel of one foot over the runs it is ``held`` ``(F,)`` in,
    each frame's step that of its stiller point (``points_m`` ``(F, K, 3)``: heel, ball),
    as ``detect`` measures a contact: a step the capture takes between two holds is no
    slide, a pivot on the ball or heel is none either."""
    ids = _run_ids(np.asarray(held, dtype=bool)[:, None])  # (F, 1)
    step = np.zeros(ids.shape)
    step[:-1, 0] = steps_m(points_m).min(axis=-1)
    step[:-1] *= (ids[1:] == ids[:-1]) & (ids[1:] > 0)  # both frames in one run
    return float(_per_run(ids, step)[0, 1:].max(initial=0.0))
