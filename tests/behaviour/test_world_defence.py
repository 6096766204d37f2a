"""The fighter defends: punches at 6 m/s from 0.6 m, blocked or evaded, on every character.

The user stands in front of the fighter and throws twelve straight punches (either hand;
at the head and at the trunk; on the target's line and 8 cm to either side), a second
apart, as 120 Hz samples between 60 Hz ticks. A punch is defended when no blow lands:
its fist meets a forearm (``strike_blocked``) or its path stays 5 cm clear of the head
and trunk. What the fighter played is read back as a body (forward kinematics,
``sparring.server.quality``), as every motion it plays must be.
"""

from __future__ import annotations

import functools
from collections import Counter
from dataclasses import dataclass

import numpy as np
import pytest

from sparring.clients.tracker_replay import attacker
from sparring.server.behaviour.world import World
from sparring.server.defence import hits
from sparring.server.input.samples import PoseSample
from sparring.server.motion import characters
from sparring.server.motion.motion import Motion
from sparring.server.quality import figures
from tests.behaviour.test_world import DT, Q, make_world, settle, still
from tests.defence.punches import punch

HEAD = np.array([0.0, 1.6, 1.2])
PUNCHES = [(h, z, x) for h in ("hand_right", "hand_left") for z in (0, 1) for x in (-0.08, 0, 0.08)]
NAMES = sorted(characters.library())
CLEAR_M = 0.05
REST = HEAD + np.array([0.3, -0.7, 0.0])  # a hand down by the hip


@dataclass
class Outcome:
    limb: str
    events: list
    onset_s: float
    clear: bool  # the path stayed CLEAR_M off the head and trunk (forearms aside)
    reaches: bool = True  # the attacker's truth: the fist gets to its target

    def kinds(self) -> list[str]:
        return [e.kind for e in self.events]

    @property
    def defended(self) -> bool:
        landed = "fighter_hit" in self.kinds()
        return not landed and ("strike_blocked" in self.kinds() or self.clear)


@dataclass
class Session:
    outcomes: list[Outcome]
    played: Motion
    events: list  # every event of the session, in order
    counts: dict  # the fighter's ``spar`` counts at the end


def _clear(world: World, pos: np.ndarray) -> bool:
    f = world.fighters[0]
    shape = hits.shape_of(f.character.skeleton.names, f.character.height_m)
    found = hits.touch(shape, f.joints_world(world_time(world)), pos, hits.LIMB_RADIUS_M + CLEAR_M)
    return found is None or found.zone == "arm"


def world_time(world: World) -> float:
    return float(world.frame_id - 1) * DT


class _Player:
    """Feeds the head at the tick rate and a limb at 120 Hz; keeps every shown pose."""

    def __init__(self, world: World, t0: float, head: bool = True) -> None:
        """``head``: also feed the still head (False: the caller sends one)."""
        self.world, self.k, self.head = world, round(t0 / DT), head
        self.roots: list[np.ndarray] = []
        self.lrots: list[np.ndarray] = []

    def until(self, t_s: float) -> list:
        events = []
        while self.k * DT <= t_s:
            t = self.k * DT
            if self.head:
                self.world.offer_sample(PoseSample("head", t, HEAD, Q, "osc"))
            events += self.world.tick(t).events
            root, lrot = self.world.fighters[0].pose(t)
            self.roots.append(root)
            self.lrots.append(lrot)
            self.k += 1
        return events


def _throw(player: _Player, t0: float, limb: str, zone: int, lateral_m: float) -> Outcome:
    world = player.world
    target = world.partner.spar.targets_m(0)[zone]
    across = np.cross([0.0, 1.0, 0.0], (target - HEAD) * [1, 0, 1])
    aim = target + lateral_m * across / np.linalg.norm(across)
    d = (aim - HEAD) * [1, 0, 1]
    d /= np.linalg.norm(d)
    t, pos, onset = punch(aim - 0.6 * d, aim + 0.1 * d, 6.0, begin_s=0.1, hold_s=0.4)
    events, clear = [], True
    for ti, p in zip(t0 + t, pos, strict=True):
        events += player.until(float(ti))
        world.offer_sample(PoseSample(limb, float(ti), p, Q, "osc"))
        clear = clear and _clear(world, p)
    events += player.until(t0 + t[-1] + 0.5)  # the fighter back in guard
    world.offer_sample(PoseSample(limb, t0 + t[-1] + 0.5, REST, Q, "osc"))
    return Outcome(limb, events, t0 + onset, clear)


@functools.cache
def session(name: str, difficulty: int) -> Session:
    world = make_world(fighters=[{"id": 0, "character": name}], spar={"difficulty": difficulty})
    return punched(world)


def punched(world: World) -> Session:
    """The twelve ``PUNCHES`` thrown at fighter 0 of ``world``, from its settling on."""
    settle(world, still(tuple(HEAD)))
    player = _Player(world, 6.0)
    for limb in ("hand_right", "hand_left"):  # both hands seen, down by the hips
        world.offer_sample(PoseSample(limb, 6.0, REST, Q, "osc"))
    player.until(6.0)
    outcomes, t0 = [], 6.1
    for limb, zone, lateral in PUNCHES:
        outcomes.append(_throw(player, t0, limb, zone, lateral))
        t0 = player.k * DT + 0.3
    tail = player.until(t0)  # what the last hand's return to rest caused
    skel = world.fighters[0].character.skeleton
    played = Motion.from_root(skel, np.array(player.roots), np.array(player.lrots), DT)
    events = [e for o in outcomes for e in o.events] + tail
    return Session(outcomes, played, events, world.partner.spar.counts[0].summary())


@pytest.mark.parametrize("name", NAMES)
def test_at_difficulty_5_nine_punches_in_ten_are_blocked_or_evaded(name: str) -> None:
    outcomes = session(name, 5).outcomes
    defended = [o.defended for o in outcomes]
    assert np.mean(defended) >= 0.9, [(o.limb, o.kinds()) for o in outcomes]


@pytest.mark.parametrize("name", NAMES)
def test_each_punch_is_seen_within_50_ms_and_answered_on_the_next_tick(name: str) -> None:
    for o in session(name, 5).outcomes:
        seen = [e for e in o.events if e.kind == "strike_incoming"]
        assert len(seen) == 1, o.kinds()
        assert 0.0 < seen[0].t_s - o.onset_s <= 0.05
        started = [e for e in o.events if e.kind == "defence_started"]
        if started:  # else defence_skipped says why
            assert started[0].t_s - seen[0].t_s <= DT + 1e-9
            assert started[0].extra["reaction_s"] == pytest.approx(started[0].t_s - seen[0].t_s)
        else:
            assert "defence_skipped" in o.kinds(), o.kinds()


def test_at_difficulty_1_clearly_fewer_are_defended() -> None:
    for name in ("master", "kid"):
        top = np.mean([o.defended for o in session(name, 5).outcomes])
        low = np.mean([o.defended for o in session(name, 1).outcomes])
        assert low <= top - 0.4, (name, low, top)


@pytest.mark.parametrize("name", NAMES)
def test_hits_and_blocks_are_counted_once_per_punch(name: str) -> None:
    for o in session(name, 5).outcomes + session(name, 1).outcomes if name == "master" else []:
        landed = [e for e in o.events if e.kind in ("fighter_hit", "strike_blocked")]
        assert len(landed) <= 1, o.kinds()


@pytest.mark.parametrize("difficulty", [1, 5])
def test_the_counts_are_the_events(difficulty: int) -> None:
    """The fighter's ``spar`` counts (``/api/state``) add up its events: strikes seen, blows
    by zone, blocks, defences started and skipped (difficulty 1 skips some, 5 hardly any)."""
    s = session("master", difficulty)
    n = Counter(e.kind for e in s.events)
    zones = Counter(e.extra["zone"] for e in s.events if e.kind == "fighter_hit")
    taken = {z: zones[z] for z in ("head", "trunk", "leg")}
    assert s.counts == {
        "incoming": n["strike_incoming"], "hits_taken": taken,
        "blocked": n["strike_blocked"], "hits_given": 0, "misses_given": 0,
        "defences": {"started": n["defence_started"], "skipped": n["defence_skipped"]},
    }  # fmt: skip
    # Each strike seen is answered once (a flinch into the held fist can be seen again).
    assert n["defence_started"] + n["defence_skipped"] == n["strike_incoming"] >= len(PUNCHES)
    assert n["defence_started"] > 0
    if difficulty == 1:
        reasons = {e.reason for e in s.events if e.kind == "defence_skipped"}
        assert "not defended at this difficulty" in reasons, reasons


@pytest.mark.parametrize("name", NAMES)
def test_defending_is_a_body(name: str) -> None:
    """Blocks, slips, ducks and flinches, read back as a body: feet still, nothing too fast,
    no joint under the floor, elbows and knees keep their bend."""
    assert_a_body(figures.measure_motion(session(name, 5).played))


def assert_a_body(q: figures.Quality) -> None:
    """The body checks every motion the fighter plays must pass."""
    assert q.worst_skating_m <= 0.01, q.skating_m
    assert q.lowest_joint_m >= -0.01, (q.lowest_joint, q.lowest_frame)
    assert q.lowest_heel_m >= -0.01, q.lowest_heel_m  # no sole under the floor
    assert q.pelvis_ratio >= 0.7
    assert q.peak_joint_speed_m_s <= 15.0, (q.fastest_joint, q.peak_joint_speed_m_s)
    assert q.root_speed_m_s <= 4.0
    assert q.bone_change_m < 1e-9
    assert q.n_flips == 0, q.flips


@functools.cache
def attacked(
    name: str,
    defend: bool = True,
    reach_m: float = 0.95,
    seconds: float = 24.0,
    range_m: float | None = 0.6,
) -> list[Outcome]:
    """The synthetic attacker (jabs, crosses, hooks at 6 m/s, head and both hands at
    120 Hz; keeping ``range_m`` from its guard to the fighter's head, or None: standing
    still) in front of a fighter at difficulty 5: one outcome per punch (with ``defend``,
    only those that reach)."""
    spar = {"difficulty": 5, "defend": defend}
    world = make_world(fighters=[{"id": 0, "character": name}], spar=spar)
    settle(world, still(tuple(HEAD)))
    player = _Player(world, 6.0, head=False)  # the attacker's head, turning as it punches
    world.offer_sample(PoseSample("hand_right", 6.0, REST, Q, "osc"))  # bodies judged from now
    player.until(6.0)
    settings = attacker.Settings(
        seed=1,
        place_m=(HEAD[0], HEAD[2]),
        speed_m_s=6.0,
        reach_m=reach_m,
        first_s=2.0,
        range_m=range_m,
    )
    att = attacker.Attacker(settings, lambda _t: world.partner.spar.targets_m(0)[0])
    events, t = [], 0.0
    while t < seconds:
        events += player.until(6.0 + t)
        for body, (pos, q) in att.poses_at(t).items():
            world.offer_sample(PoseSample(body, 6.0 + t, pos, q, "osc"))
        t += 1 / 120
    out = []
    for p in att.punches:
        if (p.reaches or not defend) and p.end_s < seconds:
            t0, t1 = 6.0 + p.onset_s - 0.05, 6.0 + p.end_s
            mine = [
                e for e in events if e.extra.get("limb") == f"hand_{p.hand}" and t0 <= e.t_s <= t1
            ]
            out.append(Outcome(f"{p.kind} {p.hand}", mine, 6.0 + p.onset_s, False))
    return out


@pytest.mark.parametrize("name", NAMES)
def test_the_synthetic_attacker_s_punches_are_seen_in_time_and_defended(name: str) -> None:
    """Every punch that reaches is seen within 50 ms of its onset, and nine in ten are
    defended, on every character: jabs, crosses and hooks at 6 m/s thrown from 0.6 m (the
    attacker keeps that range, stepping between punches). Standing still at the fighter's
    guard distance instead, the stocky fighter (the nearest) took crosses thrown from
    0.3-0.4 m, landing 70 ms after their onset: before any block is in place (0.1 s)."""
    outcomes = attacked(name)
    assert len(outcomes) >= 8, name
    assert {o.limb.split()[0] for o in outcomes} == {"jab", "cross", "hook"}
    for o in outcomes:
        seen = [e for e in o.events if e.kind == "strike_incoming"]
        assert seen and 0.0 < seen[0].t_s - o.onset_s <= 0.05, (o.limb, o.kinds())
    share = np.mean([o.defended for o in outcomes])
    assert share >= 0.9, [(o.limb, o.kinds()) for o in outcomes if not o.defended]


@pytest.mark.parametrize("name", ["master", "kid", "giant"])
def test_with_no_defence_every_reaching_punch_lands_once(name: str) -> None:
    """Hits counted against the attacker's truth: defences off, each of its punches that
    reaches (all of them at 0.8 m of reach: the fighter keeps this close) lands exactly
    once, on the body or on a guarding forearm, never twice."""
    outcomes = attacked(name, defend=False, reach_m=0.8, range_m=None)
    assert len(outcomes) >= 8 and all(o.reaches for o in outcomes)
    for o in outcomes:
        landed = [e.kind for e in o.events if e.kind in ("fighter_hit", "strike_blocked")]
        assert len(landed) == 1, (o.limb, o.kinds())
        assert "defence_started" not in o.kinds()
