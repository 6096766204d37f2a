"""A strike plan as the world will show it: faded in from the pose shown, on the floor.

The planner judges a plan against issue 11's motion-quality targets before it is played
(``adapt.fallback``); what a viewer sees is not the plan's motion alone. The fighter fades
into it from the last pose shown (``Fighter._fade_from_last``: the offset of that pose
from the plan's first fades out by a smoothstep over ``StrikePlan.blend_in_s``), and
every tick's footing holds the planted feet and keeps the soles above the floor, at the
tick rate. ``faded``, ``at_rate`` and ``on_feet`` apply the same steps to a plan's whole
motion, so the judge sees what will be played.

How long the fade lasts (``blend_in_s``): long enough that the fade adds at most about
``FADE_M_S`` times the smoothstep's 1.5 peak slope to any joint's speed, at least
``MIN_S`` and at most ``LEAD_SHARE`` of the time to contact (the fade is over before the
hit). A fixed 0.15 s swung a giant's fist from its guard at the chin to the roundhouse's
arm-down start, 0.9 m, at 16 m/s.

Frames: the plan's (the fighter's root frame when the strike starts); the start pose is
in the same frame. Pure arrays; no clock.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from sparring.server.adapt import footing
from sparring.server.behaviour import fading
from sparring.server.motion import kinematics, sampling
from sparring.server.motion.motion import Motion
from sparring.server.quality import strike as quality_strike
from sparring.server.quality.roles import Roles

Array = NDArray[np.float64]
MIN_S = 0.15
FADE_M_S = 3.0
LEAD_SHARE = 0.6


def blend_in_s(start_m: Array, first_m: Array, lead_s: float) -> float:
    """The fade's length, seconds: ``start_m`` ``(J, 3)`` the joints shown when the strike
    starts, ``first_m`` ``(J, 3)`` the plan's first frame, ``lead_s`` the time to contact."""
    gap_m = float(np.linalg.norm(start_m - first_m, axis=-1).max(initial=0.0))
    return min(max(MIN_S, gap_m / FADE_M_S), LEAD_SHARE * lead_s)


def faded(m: Motion, start: sampling.Pose, blend_s: float) -> Motion:
    """``m`` faded in from ``start`` (root ``(3,)`` m, ``lrot`` ``(J, 4)``) over
    ``blend_s``, frame by frame as the fighter does it (``fading.offset``, one weight
    for the whole body as for a strike's fade)."""
    t_s = np.arange(m.n_frames, dtype=np.float64) * m.frame_time_s
    w = sampling.smoothstep(t_s / max(blend_s, 1e-9))
    base = (m.lpos_m[0, 0], m.lrot[0])
    every = np.ones(m.lrot.shape[1], bool)
    poses = [fading.offset((m.lpos_m[k, 0], m.lrot[k]), start, base, float(w[k]), float(w[k]),
                           every) for k in range(m.n_frames)]  # fmt: skip
    root, lrot = np.array([p[0] for p in poses]), np.array([p[1] for p in poses])
    return Motion.from_root(m.skeleton, root, lrot, m.frame_time_s)


def on_feet(m: Motion, planted: NDArray[np.bool_]) -> Motion:
    """``m`` with the footing every tick gives what is shown: the feet held where
    ``planted`` ``(F, 2)`` (the plan's own contacts, ``footing.contacts``, as the fighter
    takes them) and no sole under the floor (the built-in kicks' lifting heel dips
    1.0-1.1 cm before it)."""
    root = m.lpos_m[:, 0]
    lrot = footing.hold(m.skeleton, m.lrot, root, planted, m.frame_time_s)
    return Motion.from_root(m.skeleton, root, lrot, m.frame_time_s)


def at_rate(m: Motion, rate_hz: float) -> tuple[Motion, NDArray[np.int64]]:
    """``m`` sampled every tick at ``rate_hz`` as the fighter plays it (``sampling.at_time``:
    interpolated between frames), and each tick's nearest frame of ``m``. Speeds measured
    on the ticks are what a viewer sees: central differences over a 30 Hz clip's frames
    average two frames' motion, and put a built-in kick's knee at 12.2 m/s where the
    ticks showed it at 16.3."""
    n = int(np.floor(m.duration_s * rate_hz + 1e-9)) + 1
    t_s = np.arange(n) / rate_hz
    poses = [sampling.at_time(m, float(t)) for t in t_s]
    root, lrot = np.array([p[0] for p in poses]), np.array([p[1] for p in poses])
    near = np.minimum(np.round(t_s / m.frame_time_s).astype(np.int64), m.n_frames - 1)
    return Motion.from_root(m.skeleton, root, lrot, 1.0 / rate_hz), near


def first_positions(m: Motion) -> Array:
    """``(J, 3)`` the joints of ``m``'s first frame, metres."""
    return kinematics.pose_positions(m.skeleton, m.lpos_m[0, 0], m.lrot[0])


def figures_as_seen(
    m: Motion, start: sampling.Pose, fade_s: float, tick_hz: float, roles: Roles,
    facts: quality_strike.Facts,
) -> dict[str, float]:  # fmt: skip
    """Issue 11's figures of plan motion ``m`` as the world will show it: faded in from
    ``start`` over ``fade_s``, sampled at ``tick_hz``, its feet held by its own contacts;
    ``facts`` (the plan's frames) are taken to the ticks."""
    ticks, near = at_rate(faded(m, start, fade_s), tick_hz)
    seen = on_feet(ticks, footing.contacts(m)[near])
    contact = min(round(facts.contact_frame * m.frame_time_s * tick_hz), len(near) - 1)
    at_ticks = dataclasses.replace(facts, held=facts.held[near], contact_frame=contact)
    return quality_strike.values(seen, roles, at_ticks)[0]
