"""A captured defence's approach time-warped so its cover frame comes in time to stop a punch.

A performer's defence is slow to arrive: on accad-male2(-more) the cover frame (the block
in place, the head at its farthest or lowest) comes 0.60-1.17 s after the take's first
frame, and 0.23-0.57 s after the body starts moving, where the authored covers are in
place 0.1 s (blocks) and 0.133 s (evasions) after their start. A straight punch at 6 m/s
from 0.6 m reaches the head about 0.1 s after it is seen, so only the authored timing
stops it.

The rule. The approach is the frames from ``start`` (where the last run of motion before
the cover begins, a body still meaning every joint slower than ``STILL`` of the
approach's fastest: the performer's wait in guard is dropped) to the cover frame. Its
progress is measured by the lead arc: per frame, the step of the joint that moves
farthest, summed (``lead_steps``), so no joint moves farther than the arc does. The
warped approach covers that arc by minimum jerk over ``T`` (peak rate 1.875 arc / T):
``first_guess_s`` takes ``T = 1.875 arc / PEAK_M_S``, an upper bound; the caller
(``behaviour.captured.timed``) then scales ``T`` by the peak joint speed the played
approach reaches over ``PEAK_M_S`` (speeds go as 1 / T), so the approach as played peaks
at ``PEAK_M_S``; never slower than captured. After the cover the body holds (``after``:
``HOLD_RATE`` of the captured speed for ``HOLD_S``), then plays at its own speed and
ends where it has settled (``settled_after``), at most ``TAIL_S`` of capture after it.

Measured on accad-male2(-more), from the guard, with the start at ``closing_from`` and
the played bounds of ``behaviour.captured_timing`` (joints 13.5 m/s, pelvis 3.5 m/s, at
120 Hz): covers come 0.083-0.35 s after the start on the master (the middle block
0.092 s), 0.058-0.275 s on the kid, 0.092-0.41 s on the giant (the middle block
0.117 s); the low blocks, whose arm swings round first, are the slowest.

Pure: positions in, fractional source frames out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
#: The warped approach's fastest joint, m/s: under the 15 m/s a body may reach, with room
#: for the fade from the guard (0.05 s) and the block's fist fitted onto the path.
PEAK_M_S = 14.0
#: A body at rest: every joint slower than this share of the approach's fastest (blocks
#: peak at 3-7 m/s, the slip at 1 m/s; capture jitter is 0.1-0.3 m/s).
STILL = 0.2
TAIL_S = 0.8  # at most this long (captured) after the cover: a held block, its return
#: After the cover the body stays in cover while a punch is out (the defence tests hold
#: the fist out 0.4 s; a slip's head coming back at the captured speed met it): the
#: captured frames after the cover play at ``HOLD_RATE`` of their speed for ``HOLD_S``,
#: then at their own speed.
HOLD_S = 0.45
HOLD_RATE = 0.35
#: The approach played from the capture starts where its key joints have this share of
#: their way to the cover left; the way before (a wind-up, the arm gathering) is the fade
#: from the guard's pose, inertialised, which goes the short way: on accad-male2 a middle
#: block's forearm goes 0.6 m round to a cover 0.3 m from the guard's.
CLOSING_SHARE = 0.7
CLOSING_TOL_M = 0.01  # capture jitter: a gap growing back by less still closes
MIN_JERK_PEAK = 1.875  # peak over mean rate of a minimum-jerk move


@dataclass(frozen=True, eq=False)
class Warp:
    """Where in the source each output frame is.

    source_frame: ``(N,)`` fractional source frames, one per output frame ``out_dt_s``
    apart, non-decreasing. cover: the output frame at the source's cover frame.
    approach_s: the captured approach (first source frame to the cover), warped_s: the
    warped one (output frame 0 to ``cover``), seconds.
    """

    source_frame: Array
    cover: int
    out_dt_s: float
    approach_s: float
    warped_s: float

    def __post_init__(self) -> None:
        n = self.source_frame.shape
        if len(n) != 1 or not 0 <= self.cover < n[0]:
            raise ValueError(f"source_frame {n} with cover {self.cover}")
        if np.any(np.diff(self.source_frame) < -1e-9):
            raise ValueError("source frames must not go back")
        if not self.out_dt_s > 0:
            raise ValueError(f"out_dt_s must be positive, got {self.out_dt_s}")


def lead_steps(gpos_m: Array) -> Array:
    """``(F - 1,)`` metres: per frame interval, the step of the joint moving farthest
    (positions ``(F, J, 3)``)."""
    return np.asarray(np.linalg.norm(np.diff(gpos_m, axis=0), axis=-1).max(axis=-1))


def smoothed(steps: Array) -> Array:
    """``steps`` with one-frame spikes taken out (a median of three; a knee the foot plan
    snaps for a frame is no motion of the body)."""
    padded = np.concatenate((steps[:1], steps, steps[-1:]))
    return np.asarray(np.median(np.lib.stride_tricks.sliding_window_view(padded, 3), axis=1))


def still_step_m(steps: Array, cover: int) -> float:
    """The step under which the body counts as still: ``STILL`` of the approach's longest."""
    return STILL * float(smoothed(steps)[:cover].max())


def still_before(steps: Array, cover: int) -> int:
    """Where the approach starts: the first frame of the last run of moving steps before
    ``cover`` (0 if it moves from the first frame)."""
    moving = smoothed(steps)[:cover] >= still_step_m(steps, cover)
    k = int(np.flatnonzero(moving)[-1])
    while k > 0 and moving[k - 1]:
        k -= 1
    return k


def settled_after(steps: Array, cover: int, dt_s: float) -> int:
    """The last frame to play: the first one after ``cover`` from which the body stays
    still, at most ``TAIL_S`` after the cover and within the clip."""
    last = min(len(steps), cover + round(TAIL_S / dt_s))
    moving = np.flatnonzero(smoothed(steps)[cover:last] >= still_step_m(steps, cover))
    return cover + int(moving[-1]) + 1 if moving.size else min(cover + 1, len(steps))


def approach(steps: Array, start: int, cover: int, t_s: float, out_dt_s: float) -> Array:
    """``(n + 1,)`` fractional source frames from ``start`` to ``cover``, ``out_dt_s``
    apart, ``t_s`` long: the lead arc covered by minimum jerk."""
    arc = np.concatenate(([0.0], np.cumsum(steps[start:cover])))
    n = max(1, int(np.ceil(t_s / out_dt_s - 1e-9)))
    u = np.linspace(0.0, 1.0, n + 1)
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    frames = np.arange(start, cover + 1, dtype=np.float64)
    rising = arc + 1e-12 * np.arange(len(arc))  # np.interp needs strictly rising abscissae
    return np.asarray(np.interp(s * rising[-1], rising, frames))


def after(cover: int, end: int, dt_s: float, out_dt_s: float) -> Array:
    """Fractional source frames after ``cover`` up to ``end``, ``out_dt_s`` apart: at
    ``HOLD_RATE`` for ``HOLD_S``, then at the captured speed."""
    t = np.arange(1, round(HOLD_S / out_dt_s) + 1) * out_dt_s
    held = cover + HOLD_RATE * t / dt_s
    rest = np.arange(held[-1], end + 1e-9, out_dt_s / dt_s)[1:]
    return np.minimum(np.concatenate((held, rest)), end)


def first_guess_s(steps: Array, start: int, cover: int) -> float:
    """The approach's length if its lead arc peaked at ``PEAK_M_S`` (an upper bound of the
    needed time: no joint moves farther than the arc)."""
    return MIN_JERK_PEAK * float(steps[start:cover].sum()) / PEAK_M_S


def closing_from(gap_m: Array, cover: int, start: int) -> int:
    """Where the warped approach starts: in the last run before ``cover`` (not before
    ``start``) over which ``gap_m`` ``(F,)`` (the key joints' distance from their cover
    places) only shrinks (by ``CLOSING_TOL_M`` at most going back up), the first frame
    with at most ``CLOSING_SHARE`` of the run's first gap left."""
    k = cover
    while k > start and gap_m[k - 1] >= gap_m[k : cover + 1].max() - CLOSING_TOL_M:
        k -= 1
    first = gap_m[k]
    while k < cover - 1 and gap_m[k] > CLOSING_SHARE * first:
        k += 1
    return k


def warp(
    steps: Array, cover: int, approach_s: float, dt_s: float, out_dt_s: float,
    start: int | None = None,
) -> Warp:  # fmt: skip
    """The played frames of a defence (``steps``: its ``lead_steps`` at ``dt_s``, cover
    frame ``cover``): the approach from ``start`` (default ``still_before``) warped to
    last ``approach_s`` (at most as long as captured), then the hold and return
    (``after``) up to ``settled_after``."""
    if not 0 < cover <= steps.shape[0]:
        raise ValueError(f"cover frame {cover} outside 1..{steps.shape[0]}")
    moving = still_before(steps, cover)
    start = moving if start is None else start
    end = settled_after(steps, cover, dt_s)
    t_s = min(max(approach_s, out_dt_s), (cover - moving) * dt_s)
    head = approach(steps, start, cover, t_s, out_dt_s)
    frames = np.concatenate((head, after(cover, end, dt_s, out_dt_s)))
    cover_out = len(head) - 1
    return Warp(frames, cover_out, out_dt_s, cover * dt_s, cover_out * out_dt_s)
