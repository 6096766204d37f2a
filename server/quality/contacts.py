"""Foot contacts and skating, from joint positions alone.

The rule, per foot point (ankle for the heel, ball of the foot), every frame at once: a
point is in contact while it is low (below its standing height, see
``roles.standing_feet_m``, plus ``CONTACT_HEIGHT_M``) and slow (horizontal speed below
``CONTACT_SPEED_M_S``, central differences); a contact is a run of such frames.
Speed is part of the rule because captured feet shuffle along the floor between
stances (ACCAD's advances keep the ankle within 2 cm of its standing height): a
foot moving faster than 1 cm per frame at 30 Hz is stepping, not standing. So this
figure does not see a planted foot that glides faster than that; the strike's
known support foot is measured over its whole window separately (``path_length_m``),
and pops show in the speeds.

Skating of a contact: the point's horizontal path length over the run. A foot's
skating: the largest over its points and contacts.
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
    """Contacts of ``P`` foot points.

    Attributes:
        in_contact: ``(F, P)`` whether each point is in a contact at each frame.
        skating_m: ``(P,)`` largest horizontal travel during one contact (0 if none).
        count: ``(P,)`` number of contacts.
        per_contact_m: ``(sum(count),)`` each contact's horizontal travel, point by point.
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


def path_length_m(points_m: Array) -> Array:
    """``(...)`` horizontal path length of ``(F, ..., 3)`` points over all their frames."""
    return np.asarray(steps_m(points_m).sum(axis=0))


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
    """Contacts of ``(F, P, 3)`` foot points whose standing heights are ``(P,)``."""
    low = points_m[..., 1] < np.asarray(standing_m) + height_m
    contact = low & (horizontal_speed(points_m, dt_s) < speed_m_s)
    ids = _run_ids(contact)
    step = np.vstack((steps_m(points_m), np.zeros((1, contact.shape[1]))))
    step[:-1] *= (ids[1:] == ids[:-1]) & (ids[1:] > 0)  # both frames in one contact
    travel = _per_run(ids, step)[:, 1:]
    count = ids.max(axis=0, initial=0)
    real = np.arange(travel.shape[1])[None, :] < count[:, None]  # the runs each point had
    return Contacts(contact, travel.max(axis=1, initial=0.0), count, travel[real])
