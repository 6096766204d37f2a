"""Where the fighter wants to be: in striking range of the user's head, facing it.

Pure geometry on the floor plane. The band scales with the character's height
because reach does: a punch lands about 0.35 h in front of the pelvis and a kick
about 0.5 h, so between ``BAND_H`` the fighter can do both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

BAND_H = (0.36, 0.58)  # striking band, as fractions of the character's height
FACE_TOLERANCE_RAD = np.deg2rad(20.0)
START_DISTANCE_M = 2.0  # the paper: the fighter starts 2 m in front of the user
# Steps are played faster than their clips: the built-in ones take 1.13 s for 0.3 m, a
# fighter's step 0.3-0.6 s (here 0.9 s at the least urgent, 0.57 s at the most; the
# character's cadence scales both). Up to 2.5 times kept the user in the band a little more
# often (0.93 against 0.92 over four minutes), but put the pelvis at 3.0-3.5 m/s, past the
# 2.5-2.6 m/s of ACCAD's quick and super-fast advances; at 2, 2.1-2.3 m/s.
MIN_STEP_RATE = 1.25
MAX_STEP_RATE = 2.0
LEAD_S = 0.0  # steps are chosen for where the user will be this much later
#: A step starts once the user is this share of the band's half-width off its middle, and
#: is as long as it takes to bring them back to the middle: stepping only once the user had
#: left the band, the fighter spent its whole step (0.6-0.9 s) outside it.
TRIGGER_SHARE = 0.5
VELOCITY_TAU_S = 0.15  # the user's velocity, smoothed over about this long


@dataclass(frozen=True)
class StepChoice:
    """The step to take (``None``: stay), the heading to turn to meanwhile, and how fast to
    play the step's clip (1: its own pace)."""

    step: str | None
    yaw_rad: float
    rate: float = 1.0
    length_m: float | None = None  # how far to step (None: as far as the clip goes)


def heading_to(from_m: NDArray[np.float64], to_m: NDArray[np.float64]) -> float:
    """Yaw (about +Y, 0 = facing +Z) that faces from one floor point to another."""
    d = np.asarray(to_m, dtype=np.float64) - np.asarray(from_m, dtype=np.float64)
    return float(np.arctan2(d[0], d[2]))


def wrap_rad(a: float) -> float:
    """An angle in (-pi, pi]."""
    return float(np.pi - np.mod(np.pi - a, 2.0 * np.pi))


def band_m(height_m: float) -> tuple[float, float]:
    return BAND_H[0] * height_m, BAND_H[1] * height_m


def choose_step(
    root_m: NDArray[np.float64], yaw_rad: float, head_m: NDArray[np.float64], height_m: float
) -> StepChoice:
    """Which step keeps the head in the striking band and in front.

    ``root_m``, ``head_m``: ``(3,)`` world positions (only x and z are used).
    """
    offset = np.asarray(head_m, dtype=np.float64) - np.asarray(root_m, dtype=np.float64)
    distance = float(np.hypot(offset[0], offset[2]))
    face = heading_to(root_m, head_m)
    turn = wrap_rad(face - yaw_rad)
    near, far = band_m(height_m)
    half, mid = 0.5 * (far - near), 0.5 * (far + near)
    out = max(distance - far, near - distance) / half  # > 0: out of the band
    if abs(distance - mid) > TRIGGER_SHARE * half:
        step = "step-forward" if distance > mid else "step-back"
        return StepChoice(step, face, step_rate(out), abs(distance - mid))
    if abs(turn) > FACE_TOLERANCE_RAD:
        # Circle round the user: a step to the side the user went, turning meanwhile.
        side = "step-left" if turn > 0 else "step-right"
        return StepChoice(side, face, step_rate(abs(turn) / FACE_TOLERANCE_RAD - 1.0))
    return StepChoice(None, yaw_rad)


def step_rate(urgency: float) -> float:
    """A step's pace: its clip's own (1) for a user just out of the band or just off the
    facing, up to ``MAX_STEP_RATE`` for one half a band width out, or twice the tolerance
    off (``urgency`` 1): a user walking off is followed, not watched leaving."""
    return MIN_STEP_RATE + (MAX_STEP_RATE - MIN_STEP_RATE) * min(max(urgency, 0.0), 1.0)


def cadence(leg_ratio: float) -> float:
    """How much faster than its clip a character with legs ``leg_ratio`` times the actor's
    steps (dynamic similarity at equal Froude number: a step's time goes as the square root of
    the leg's length), so the kid (0.79) steps 1.12 times as fast and the giant (1.14) 0.94."""
    return float(1.0 / np.sqrt(leg_ratio))


def start_pose(head_m: NDArray[np.float64] | None) -> tuple[NDArray[np.float64], float]:
    """The fighter's first place: ``START_DISTANCE_M`` in front of the user, facing them.

    With no head yet, the room's far side facing the centre.
    """
    if head_m is None:
        return np.array([0.0, 0.0, START_DISTANCE_M]), np.pi
    head = np.asarray(head_m, dtype=np.float64)
    centre_dir = -head[[0, 2]]
    n = float(np.linalg.norm(centre_dir))
    d = centre_dir / n if n > 1e-6 else np.array([0.0, 1.0])
    root = np.array([head[0] + START_DISTANCE_M * d[0], 0.0, head[2] + START_DISTANCE_M * d[1]])
    return root, heading_to(root, head)


class HeadLead:
    """How fast the user walks: their head's floor velocity, smoothed (exponentially,
    ``VELOCITY_TAU_S``), so that a step keeps up with them. Pure state; time is ``t_s``.

    Steps are still chosen for where the user is, not where they are going: chosen for
    the head 0.4 s ahead (with steps played up to 2.5 times their pace), the fighter kept a
    walking user in its band 0.86-0.90 of the time instead of 0.72-0.90, but chased the
    synthetic attacker, who steps to keep its range, into every punch (kid and stocky
    defended 0.3 of them)."""

    def __init__(self) -> None:
        self._last: tuple[float, NDArray[np.float64]] | None = None
        self.velocity_m_s = np.zeros(3)

    def update(self, t_s: float, head_m: NDArray[np.float64]) -> None:
        """Take the head at ``t_s`` (``(3,)`` m); a gap over a second restarts from rest."""
        head = np.asarray(head_m, dtype=np.float64) * [1.0, 0.0, 1.0]
        if self._last is not None:
            dt = t_s - self._last[0]
            if dt > 1.0:
                self.velocity_m_s = np.zeros(3)
            elif dt > 0.0:
                k = 1.0 - np.exp(-dt / VELOCITY_TAU_S)
                self.velocity_m_s += k * ((head - self._last[1]) / dt - self.velocity_m_s)
        self._last = (t_s, head)
