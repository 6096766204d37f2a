"""A fighter caught mid-step still blocks: the user backs off, the fighter steps in after
them, and a 6 m/s punch from the user's guard (0.5-0.7 m off) meets it in the step.

The block is layered over the step (``behaviour.layering``: the upper body only), so the
feet stay the step's. Each character takes two punches (right hand at the head, left hand
at the trunk), each thrown as a step starts, carried by the user's body still backing off.
What was played is read back as a body.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import pytest

from sparring.server.behaviour.world import World
from sparring.server.input.samples import PoseSample
from sparring.server.motion import characters
from sparring.server.motion.motion import Motion
from sparring.server.quality import figures
from tests.behaviour.test_world import DT, Q, make_world, settle, still
from tests.defence.punches import punch

HEAD = np.array([0.0, 1.6, 1.2])
BACK_M = np.array([0.0, 0.0, 0.45])  # the user backs off this far, away from the fighter
BACK_S = 0.6
GUARD_M = np.array([0.15, -0.10, 0.25])  # the left fist from the head: aside, under, ahead
NAMES = sorted(characters.library())
PUNCHES = (("hand_right", 0), ("hand_left", 1))  # (hand, zone: 0 head, 1 trunk)


@dataclass
class Stepped:
    kinds: list[list[str]]  # the events of each punch
    started: list[dict]  # each defence_started's extra
    played: Motion


class _User:
    """The user's head (at the tick rate, backing off on cue) and hands in a guard before
    the chin, moving with the head; a punching hand is fed by the punch (120 Hz)."""

    def __init__(self, world: World, t0: float) -> None:
        self.world, self.k = world, round(t0 / DT)
        self.walk: tuple[float, np.ndarray, np.ndarray] = (t0, HEAD, HEAD)
        self.punching: str | None = None
        self.roots: list[np.ndarray] = []
        self.lrots: list[np.ndarray] = []
        self.events: list = []

    def head(self, t_s: float) -> np.ndarray:
        t0, a, b = self.walk
        u = float(np.clip((t_s - t0) / BACK_S, 0.0, 1.0))
        return a + (b - a) * (3 * u**2 - 2 * u**3)

    def guard(self, hand: str, t_s: float) -> np.ndarray:
        """``(3,)`` the hand's guard, facing the fighter."""
        head = self.head(t_s)
        ahead = (self.world.fighters[0].root_m - head) * [1, 0, 1]
        ahead /= np.linalg.norm(ahead)
        left = np.cross([0.0, 1.0, 0.0], ahead)  # the user's left, facing the fighter
        side = GUARD_M[0] if hand == "hand_left" else -GUARD_M[0]
        return head + side * left + [0.0, GUARD_M[1], 0.0] + GUARD_M[2] * ahead

    def until(self, t_s: float) -> None:
        while self.k * DT <= t_s:
            t = self.k * DT
            head = self.head(t)
            self.world.offer_sample(PoseSample("head", t, head, Q, "osc"))
            for hand in ("hand_right", "hand_left"):
                if hand != self.punching:
                    self.world.offer_sample(PoseSample(hand, t, self.guard(hand, t), Q, "osc"))
            self.events += self.world.tick(t).events
            root, lrot = self.world.fighters[0].pose(t)
            self.roots.append(root)
            self.lrots.append(lrot)
            self.k += 1


def _punch_into_a_step(user: _User, limb: str, zone: int) -> list:
    """The user backs off; once the fighter steps after them, ``limb`` punches at ``zone``
    (leaving 0.1 s into the step). The events from the punch's start on."""
    world, f = user.world, user.world.fighters[0]
    t = user.k * DT
    user.walk = (t, user.head(t), user.head(t) + BACK_M)
    running = f.playing  # a step already under way may end before the punch arrives
    while not f.stepping() or f.playing is running:
        user.until(user.k * DT)
        assert user.k * DT < t + 3.0, "the fighter never stepped after the user"
    t0 = user.k * DT  # the punch's samples hold still for 0.1 s, then it leaves
    target = world.partner.spar.targets_m(0)[zone]
    start = user.guard(limb, t0)
    d = (target - start) / np.linalg.norm(target - start)
    times, pos, _ = punch(start, target + 0.1 * d, 6.0, begin_s=0.1, hold_s=0.4)
    before, user.punching = len(user.events), limb
    for ti, p in zip(t0 + times, pos, strict=True):
        user.until(float(ti))
        carried = user.guard(limb, float(ti)) - start  # the body still backing off
        world.offer_sample(PoseSample(limb, float(ti), p + carried, Q, "osc"))
    user.punching = None
    user.until(t0 + times[-1] + 0.8)  # the hand back at rest, the fighter in guard
    return user.events[before:]


@functools.cache
def stepped(name: str) -> Stepped:
    world = make_world(fighters=[{"id": 0, "character": name}], spar={"difficulty": 5})
    settle(world, still(tuple(HEAD)))
    user = _User(world, 6.0)
    user.until(6.5)
    kinds: list[list[str]] = []
    started: list[dict] = []
    for limb, zone in PUNCHES:
        events = _punch_into_a_step(user, limb, zone)
        kinds.append([e.kind for e in events if e.extra.get("limb") == limb])
        started += [e.extra for e in events if e.kind == "defence_started"]
    skel = world.fighters[0].character.skeleton
    played = Motion.from_root(skel, np.array(user.roots), np.array(user.lrots), DT)
    return Stepped(kinds, started, played)


def _blocked(kinds: list[str]) -> bool:
    return "strike_blocked" in kinds and "fighter_hit" not in kinds


@pytest.mark.parametrize("name", NAMES)
def test_a_punch_into_a_step_is_answered_by_a_block_over_the_step(name: str) -> None:
    """Every punch is seen and answered with a block raised over the step; the head punch
    is blocked on every character."""
    s = stepped(name)
    head, _trunk = s.kinds
    assert _blocked(head), head
    for kinds in s.kinds:
        assert "strike_incoming" in kinds and "defence_skipped" not in kinds, kinds
    # one block per strike seen (the scripted fist passes through a forearm: seen again)
    assert len(s.started) >= len(PUNCHES)
    assert all(e["stepping"] and e["defence"] == "block" for e in s.started), s.started


def test_five_punches_in_six_into_a_step_are_blocked() -> None:
    """Over every character, head and trunk. Not yet all trunk punches: thrown from the
    chin down, the kid's is taken for a head punch (its straight path passes the head
    first), and the stocky fighter's wide trunk is touched before the low block's forearm."""
    outcomes = [_blocked(k) for name in NAMES for k in stepped(name).kinds]
    assert np.mean(outcomes) >= 5 / 6, outcomes


@pytest.mark.parametrize("name", NAMES)
def test_blocking_over_a_step_is_a_body(name: str) -> None:
    q = figures.measure_motion(stepped(name).played)
    assert q.worst_skating_m <= 0.01, q.skating_m
    assert q.lowest_joint_m >= -0.01, (q.lowest_joint, q.lowest_frame)
    assert q.peak_joint_speed_m_s <= 15.0, (q.fastest_joint, q.peak_joint_speed_m_s)
    assert q.root_speed_m_s <= 4.0
    assert q.bone_change_m < 1e-9
    assert q.n_flips == 0, q.flips
