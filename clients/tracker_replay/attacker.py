"""A synthetic attacker: a tracked user (head and both hands) throwing punches at the fighter.

Pure and deterministic: the same seed and the same targets give the same poses and punches
(no clock, no randomness at call time). World frame of ../shared/CONVENTIONS.md (metres,
Y up); the user's own frame faces the fighter (+Z forward, +X the user's left).

- The head stands at ``place_m`` (x, z on the floor) at ``head_height_m``, swaying a few
  centimetres (under 0.05 m/s), and faces the fighter's head.
- With ``range_m`` the attacker keeps its range, as a boxer does: in each rest between
  punches it steps along the line to the fighter's head (as read for the punch before) so
  that its guard fists are ``range_m`` from it, at most ``MAX_STEP_M`` per rest, on a
  minimum-jerk ramp over the rest's first ``STEP_S`` (about 1 m/s at its peak); it
  stands still while it punches.
- The hands rest in a guard in front of the chin: 0.25 m forward, 0.15 m to each side,
  0.10 m under the head, turning with the head.
- Punches, one at a time, from a seeded schedule: ``jab`` (the lead, left, hand straight),
  ``cross`` (the rear, right, hand straight) or ``hook`` (either hand on a horizontal arc
  bowed 0.2 m outward). Each runs from the guard to the target on a minimum-jerk profile
  whose peak speed is the punch's (``strokes``), holds 40 ms, and returns to the guard in
  1.5 times as long. A target farther than ``reach_m`` from the shoulder is not reached:
  the hand stops on the line at that reach. Then a rest of 0.8-2.5 s.
- The target is ``target_at(start_s)``, the fighter's head when the punch starts (read
  once, so a replay is pure given that history). The head turns to face it while the
  punch lasts, the guard with it, so between punches only the sway moves the hands.

Ground truth per punch (``Punch``, times on the replay's clock, seconds from its t = 0):

- ``start_s``: the hand leaves the guard (speed 0, rising).
- ``onset_s``: the first time after ``start_s`` at which the hand's world speed reaches
  ``ONSET_SPEED_M_S`` (0.2 m/s), solved exactly on the stroke's profile (a few ms after
  ``start_s``). Before it, since the previous punch ended, the hand rests in the guard,
  moving only with the head (its sway, under 0.05 m/s, and with ``range_m`` its step,
  done 0.2 s or more before the next start).
- ``peak_s``: the stroke's peak speed, ``speed_m_s``.
- ``contact_s``: the first time the hand's path comes closest to ``target_m``, and
  ``closest_m`` that distance (0 when ``reaches``; the end of the way out for a straight
  punch that reaches).
"""

from __future__ import annotations

import bisect
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sparring.clients.tracker_replay import strokes
from sparring.server.adapt.vec import smoothstep5
from sparring.server.behaviour.locomotion import heading_to, wrap_rad
from sparring.server.motion import quat

Array = NDArray[np.float64]
Pose = tuple[Array, Array]
TargetAt = Callable[[float], ArrayLike]

BODIES = ("head", "hand_left", "hand_right")
KINDS = ("jab", "cross", "hook")
ONSET_SPEED_M_S = 0.2
SPEED_RANGE_M_S = (4.0, 10.0)
GAP_RANGE_S = (0.8, 2.5)  # rest in the guard between one punch's end and the next start
REACH_M = 0.75  # shoulder to fist
GUARD_M = np.array([0.15, -0.10, 0.25])  # the left fist from the head, user's frame
SHOULDER_M = np.array([0.18, -0.22, 0.0])  # the left shoulder from the head
HOOK_BULGE_M = 0.2
HOLD_S = 0.04
RETURN_SLOWER = 1.5
MIN_STROKE_M = 0.05  # a target this close to the fist is not punched at
MAX_STEP_M = 0.4
STEP_S = 0.6
_MIRROR = np.array([-1.0, 1.0, 1.0])  # left -> right in the user's frame
_FORWARD = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class Settings:
    """The attacker's choices: ``speed_m_s`` None draws each punch's in ``SPEED_RANGE_M_S``."""

    seed: int = 0
    # Off the room's centre: the server places the fighter 2 m away towards the centre, and
    # from the centre itself that side would be chosen by the sway's first few millimetres.
    place_m: tuple[float, float] = (0.0, -0.4)
    head_height_m: float = 1.65
    speed_m_s: float | None = None
    reach_m: float = REACH_M
    first_s: float = 1.0
    range_m: float | None = None  # guard fists to the fighter's head; None: stand still

    def __post_init__(self) -> None:
        if self.range_m is not None and not 0.2 <= self.range_m <= 2.0:
            raise ValueError(f"range_m must be within 0.2..2, got {self.range_m}")
        if self.speed_m_s is not None and not 0.5 <= self.speed_m_s <= 30.0:
            raise ValueError(f"speed_m_s must be within 0.5..30, got {self.speed_m_s}")
        if self.reach_m <= float(np.linalg.norm(GUARD_M - SHOULDER_M)):
            raise ValueError(f"reach_m {self.reach_m} does not reach past the guard")


def _ramp(x: float) -> float:
    """The minimum-jerk ramp at one ``x`` (0 before 0, 1 after 1)."""
    return float(smoothstep5(np.asarray(x, dtype=np.float64)))


def head_m(
    settings: Settings, t_s: float, place_m: tuple[float, float] | Array | None = None
) -> Array:
    """``(3,)`` the head at ``t_s``: at ``place_m`` (x, z; default the settings') at head
    height, swaying (peak 0.05 m/s)."""
    w = 2.0 * np.pi * t_s
    x, z = settings.place_m if place_m is None else (float(place_m[0]), float(place_m[1]))
    sway = (0.03 * np.sin(w / 4.7), 0.01 * np.sin(w / 3.1), 0.02 * np.sin(w / 6.3 + 1.0))
    return np.array((x, settings.head_height_m, z)) + sway


def in_user_frame(head: Array, yaw_rad: float, offset_m: Array, hand: str) -> Array:
    """``(3,)`` world point at the left-side ``offset_m`` (mirrored for ``hand`` "right")."""
    side = offset_m if hand == "left" else offset_m * _MIRROR
    return head + quat.apply(quat.yaw_rotation(yaw_rad), side)


@dataclass(frozen=True, eq=False)
class Punch:
    """One punch and its ground truth (see the module docstring for the times)."""

    index: int
    kind: str
    hand: str  # the user's own "left" or "right"
    target_m: Array  # (3,) the fighter's head at start_s
    stroke: strokes.Stroke
    aim: Array  # (4,) the fist's rotation at full extension: +Z towards the target
    onset_s: float
    contact_s: float
    closest_m: float
    reaches: bool

    @property
    def start_s(self) -> float:
        return self.stroke.start_s

    @property
    def peak_s(self) -> float:
        return self.stroke.start_s + 0.5 * self.stroke.duration_s

    @property
    def start_distance_m(self) -> float:
        """From the fist in its guard to the target when the punch starts."""
        return float(np.linalg.norm(self.target_m - self.stroke.points_m[0]))

    @property
    def return_s(self) -> float:
        return self.stroke.end_s + HOLD_S

    @property
    def end_s(self) -> float:
        """Back in the guard."""
        return self.return_s + RETURN_SLOWER * self.stroke.duration_s

    def hand_at(self, t_s: float, guard: Pose) -> Pose:
        """The punching hand's pose at ``t_s`` in ``[start_s, end_s)``, given its guard now."""
        if t_s < self.return_s:
            pos, weight = self.stroke.at(t_s), float(self.stroke.progress(t_s))
        else:
            back = _ramp((t_s - self.return_s) / (self.end_s - self.return_s))
            end = self.stroke.points_m[-1]
            pos, weight = end + (guard[0] - end) * back, 1.0 - back
        return pos, quat.slerp(guard[1], self.aim, weight)

    def truth(self) -> dict[str, Any]:
        """The JSON-ready ground truth (seconds on the replay's clock, world metres)."""
        start = self.stroke.points_m[0]
        return {
            "index": self.index, "kind": self.kind, "hand": self.hand,
            "body": f"hand_{self.hand}", "speed_m_s": self.stroke.speed_m_s,
            "start_s": self.start_s, "onset_s": self.onset_s, "peak_s": self.peak_s,
            "contact_s": self.contact_s, "end_s": self.end_s, "closest_m": self.closest_m,
            "reaches": self.reaches, "target_m": self.target_m.tolist(),
            "start_m": start.tolist(), "reach_end_m": self.stroke.points_m[-1].tolist(),
            "start_distance_m": self.start_distance_m,
        }  # fmt: skip


def stroke_points(kind: str, hand: str, guard_m: Array, end_m: Array, yaw_rad: float) -> Array:
    """``(N, 3)`` the way out from the guard to ``end_m``: straight, or a hook's outward arc."""
    if kind != "hook":
        return strokes.arc_points(guard_m, end_m, np.zeros(3), 0.0)
    outward = quat.apply(quat.yaw_rotation(yaw_rad), [1.0 if hand == "left" else -1.0, 0, 0])
    side = strokes.hook_side(end_m - guard_m, outward)
    return strokes.arc_points(guard_m, end_m, side, HOOK_BULGE_M)


class Attacker:
    """The attacker's poses over time; punches are drawn as time reaches them.

    ``target_at(t_s)`` gives the fighter's head (``(3,)`` world m) and is called once at
    t = 0 (to face it) and once per punch, at its start.
    """

    def __init__(self, settings: Settings, target_at: TargetAt) -> None:
        self.settings = settings
        self.punches: list[Punch] = []
        self._target_at = target_at
        self._rng = np.random.default_rng(settings.seed)
        first = np.asarray(target_at(0.0), dtype=np.float64)
        place = np.array(settings.place_m, dtype=np.float64)
        # (start_s, from, to): the feet's moves on the floor (x, z), one per rest at most
        self._moves: list[tuple[float, Array, Array]] = [(0.0, place, place)]
        yaw0 = heading_to(head_m(settings, 0.0), first)
        self._step_towards(0.0, first)
        # (start_s, end_s, from, to): the head turns towards each punch's target meanwhile
        self._turns: list[tuple[float, float, float, float]] = [(0.0, 1.0, yaw0, yaw0)]
        self._next_s = settings.first_s

    def place_at(self, t_s: float) -> Array:
        """``(2,)`` where the attacker stands (x, z) at ``t_s``, stepping with its range."""
        i = max(bisect.bisect_right(self._moves, t_s, key=lambda move: move[0]) - 1, 0)
        start, a, b = self._moves[i]
        return a + (b - a) * _ramp((t_s - start) / STEP_S)

    def head_at(self, t_s: float) -> Array:
        """``(3,)`` the head at ``t_s``."""
        return head_m(self.settings, t_s, self.place_at(t_s))

    def _step_towards(self, start_s: float, target: Array) -> None:
        """Plan the step of the rest from ``start_s`` that keeps ``range_m`` to ``target``."""
        if self.settings.range_m is None:
            return
        here = self.place_at(start_s)
        way = target[[0, 2]] - here
        dist = float(np.linalg.norm(way))
        if dist < 1e-6:
            return
        # facing the target, a guard fist is GUARD_M off the head: to its side, under, ahead
        side, under, ahead = GUARD_M
        rise = float(target[1]) - self.settings.head_height_m - float(under)
        flat = np.sqrt(max(self.settings.range_m**2 - side**2 - rise**2, 0.0))
        move = float(np.clip(dist - ahead - flat, -MAX_STEP_M, MAX_STEP_M))
        self._moves.append((start_s, here, here + move * way / dist))

    def yaw_at(self, t_s: float) -> float:
        """Where the user faces at ``t_s`` (yaw about +Y, 0 facing +Z), radians."""
        i = max(bisect.bisect_right(self._turns, t_s, key=lambda turn: turn[0]) - 1, 0)
        start, end, yaw0, yaw1 = self._turns[i]
        return yaw0 + wrap_rad(yaw1 - yaw0) * _ramp((t_s - start) / (end - start))

    def guard(self, t_s: float, hand: str) -> Pose:
        """A hand's guard pose at ``t_s``: position ``(3,)`` and rotation ``(4,)``."""
        yaw = self.yaw_at(t_s)
        pos = in_user_frame(self.head_at(t_s), yaw, GUARD_M, hand)
        return pos, quat.yaw_rotation(yaw)

    def poses_at(self, t_s: float) -> dict[str, Pose]:
        """Every body's pose at ``t_s``: ``{name: (pos (3,) m, quat (4,) x,y,z,w)}``."""
        self._throw_until(t_s)
        yaw = self.yaw_at(t_s)
        poses = {"head": (self.head_at(t_s), quat.yaw_rotation(yaw))}
        punch = self._punch_at(t_s)
        for hand in ("left", "right"):
            pose = self.guard(t_s, hand)
            if punch is not None and punch.hand == hand:
                pose = punch.hand_at(t_s, pose)
            poses[f"hand_{hand}"] = pose
        return poses

    def _punch_at(self, t_s: float) -> Punch | None:
        """The punch running at ``t_s`` (from its start to its end), if any."""
        i = bisect.bisect_right(self.punches, t_s, key=lambda p: p.start_s) - 1
        return self.punches[i] if i >= 0 and t_s < self.punches[i].end_s else None

    def _throw_until(self, t_s: float) -> None:
        while self._next_s <= t_s:
            self._throw(self._next_s)

    def _draw(self) -> tuple[str, str, float, float]:
        """Kind, hand, speed, rest after: four draws a punch whatever its kind, so the
        stream (and every later punch) does not depend on the targets."""
        kind = KINDS[int(self._rng.integers(len(KINDS)))]
        hook_hand = "left" if self._rng.random() < 0.5 else "right"
        speed = float(self._rng.uniform(*SPEED_RANGE_M_S))
        rest = float(self._rng.uniform(*GAP_RANGE_S))
        hand = {"jab": "left", "cross": "right"}.get(kind, hook_hand)
        return kind, hand, self.settings.speed_m_s or speed, rest

    def _throw(self, start_s: float) -> None:
        kind, hand, speed, rest = self._draw()
        target = np.array(self._target_at(start_s), dtype=np.float64)
        punch = self._punch(start_s, kind, hand, speed, target)
        self._next_s = (punch.end_s if punch is not None else start_s) + rest
        self._step_towards(punch.end_s if punch is not None else start_s, target)
        if punch is not None:
            self.punches.append(punch)
            head = self.head_at(start_s)
            turn = (self.yaw_at(start_s), heading_to(head, target))
            self._turns.append((start_s, punch.end_s, *turn))

    def _punch(
        self, start_s: float, kind: str, hand: str, speed: float, target: Array
    ) -> Punch | None:
        way = self._way_out(start_s, kind, hand, target)
        if way is None:
            return None
        points, shoulder = way
        stroke = strokes.Stroke(points, start_s, speed)
        contact_s, closest = stroke.closest(target)
        reaches = bool(np.linalg.norm(target - shoulder) <= self.settings.reach_m)
        aim = quat.between(_FORWARD, target - points[0])
        onset = stroke.onset_s(ONSET_SPEED_M_S)
        return Punch(
            len(self.punches), kind, hand, target, stroke, aim, onset, contact_s, closest, reaches
        )

    def _way_out(
        self, start_s: float, kind: str, hand: str, target: Array
    ) -> tuple[Array, Array] | None:
        """The stroke's ``(N, 3)`` points and the ``(3,)`` shoulder of a punch starting at
        ``start_s``; None if the target is at the fist already."""
        head, yaw = self.head_at(start_s), self.yaw_at(start_s)
        guard = in_user_frame(head, yaw, GUARD_M, hand)
        shoulder = in_user_frame(head, yaw, SHOULDER_M, hand)
        reach = self.settings.reach_m
        end = strokes.reach_end(guard, target, shoulder, reach)
        if np.linalg.norm(end - guard) < MIN_STROKE_M:
            return None
        points = stroke_points(kind, hand, guard, end, yaw)
        return strokes.within_reach(points, shoulder, reach), shoulder
