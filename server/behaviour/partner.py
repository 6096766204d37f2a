"""The sparring partner's side of the world: the user's limbs, blows both ways, defences.

``Partner`` is the part of ``World`` that watches the user's hands and feet: it keeps them
tracked (``limbs``), judges each accepted sample against the fighters as the last tick
showed them (``spar``: incoming strikes, hits, blocks), makes a fighter that is hit flinch,
and has the ``defender`` plan and start defences (with a database's captured defences,
adapted per character by the planner's worker: ``captured``). ``spar`` counts all of it per fighter,
with the fighter's own strikes that hit or missed the user (``blow_given``). It appends
the events it causes to the callable the world gives it and reads the fighters it is
handed; no clock, no sockets.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sparring.protocol.messages import Event
from sparring.server.behaviour.autonomy import Autonomy, opening
from sparring.server.behaviour.clips import ClipLibrary
from sparring.server.behaviour.defence_jobs import CapturedSource, Submit
from sparring.server.behaviour.defending import Defender
from sparring.server.behaviour.fighter import Fighter, State
from sparring.server.behaviour.limbs import LimbHistory, TrackedLimbs
from sparring.server.behaviour.spar import SparWatch
from sparring.server.config import Config
from sparring.server.defence import hits
from sparring.server.defence.incoming import Threat
from sparring.server.input.samples import PoseSample
from sparring.server.motion import quat
from sparring.server.motion.characters import Character

Busy = Callable[[int], bool]  # whether a fighter has a strike being prepared


class Partner:
    def __init__(
        self, cfg: Config, library: ClipLibrary, emit: Callable[[Event], None],
        submit: Submit | None = None,
    ) -> None:  # fmt: skip
        """``submit``: where the database's defences are adapted (the strike planner's
        worker); None, or no database in ``cfg``: the library's defences only."""
        self.limbs = TrackedLimbs(cfg.tracking)
        self.head_history = LimbHistory()  # the user's body motion, taken out of a punch's
        self.spar = SparWatch()
        spar = cfg.spar
        self.defender = Defender(library, spar.difficulty, spar.seed) if spar.defend else None
        own = spar.captured_defences and cfg.database is not None and self.defender is not None
        self.captured = CapturedSource(submit) if own and submit is not None else None
        self._shapes: dict[str, hits.BodyShape] = {}
        self.autonomy = Autonomy(spar.difficulty, spar.seed + 1)
        self.autonomous = spar.autonomous
        self.emit = emit

    def head(self, sample: PoseSample) -> None:
        """An accepted head sample."""
        forward = quat.apply(sample.quat, np.array([0.0, 0.0, 1.0]))
        yaw = float(np.arctan2(forward[0], forward[2]))
        self.head_history.push(sample.t_s, sample.pos_m, yaw)

    def limb(self, sample: PoseSample, fighters: dict[int, Fighter], busy: Busy) -> bool:
        """A hand or foot sample: True if accepted (and judged)."""
        if not self.limbs.offer(sample):
            return False
        history = self.limbs.history[sample.body]
        for event in self.spar.on_limb(sample.body, sample.t_s, history, self.head_history):
            self.emit(event)
            if event.kind == "fighter_hit" and event.fighter_id in fighters:
                push = np.asarray(event.extra["direction"])
                fighters[event.fighter_id].flinch(push, event.extra["zone"], sample.t_s)
        while self.spar.threats:
            fid, threat = self.spar.threats.pop(0)
            if fid in fighters:
                self._consider(fid, fighters[fid], threat, busy(fid))
        return True

    def defences_for(self, character: Character) -> None:
        """Have the database's defences adapted onto ``character`` (once), off the tick."""
        if self.captured is not None:
            self.captured.ask(character)

    def collect_defences(self) -> None:
        """Hand the defender the characters' captured defences adapted since the last tick."""
        if self.captured is not None and self.defender is not None:
            for name, defences in self.captured.ready():
                self.defender.use_captured(name, defences)

    def _consider(self, fid: int, f: Fighter, threat: Threat, busy: bool) -> None:
        if self.defender is None:
            return
        stance = _stance(f, busy)
        stepping = stance == "stepping"
        reason = "not in guard" if stance is None else None
        root, yaw = f.facing_shown(threat.t_s) if stepping else (f.root_m, f.yaw_rad)
        reason = reason or self.defender.consider(
            fid, threat, f.character, root, yaw, blocks_only=stepping
        )
        if reason is not None:
            self._skip(fid, threat.t_s, reason, {"limb": threat.limb, "target": threat.target})

    def start_defence(self, fid: int, fighter: Fighter, busy: bool, now_s: float) -> None:
        """Start the defence planned for this tick, if any (in guard, no strike coming)."""
        planned = None if self.defender is None else self.defender.due(fid, now_s)
        if planned is None:
            return
        stance = _stance(fighter, busy)
        stepping = stance == "stepping"
        if stance is None:
            self._skip(fid, now_s, "not in guard", {"limb": planned.limb})
            return
        if stepping and planned.fit.cover.defence != "block":
            self._skip(fid, now_s, "stepping: only a block can be raised", {"limb": planned.limb})
            return
        if stepping:
            fighter.block_stepping(planned.fit, now_s, planned.captured)
        else:
            fighter.defend(planned.fit, now_s, planned.captured)
        fit = planned.fit
        started: dict[str, Any] = {
            "clip": fit.cover.clip, "defence": fit.cover.defence, "limb": planned.limb,
            "reaction_s": now_s - planned.seen_s, "fit_m": float(np.linalg.norm(fit.offset_m)),
            "stepping": stepping,
        }  # fmt: skip
        self.spar.tally(fid).defences["started"] += 1
        self.emit(Event("defence_started", now_s, fighter_id=fid, extra=started))

    def _skip(self, fid: int, t_s: float, reason: str, extra: dict[str, Any]) -> None:
        self.spar.tally(fid).defences["skipped"] += 1
        self.emit(Event("defence_skipped", t_s, fighter_id=fid, reason=reason, extra=extra))

    def blow_given(self, fid: int, hit: bool) -> None:
        """Fighter ``fid``'s strike reached its contact: it hit the user, or missed."""
        counts = self.spar.tally(fid)
        if hit:
            counts.hits_given += 1
        else:
            counts.misses_given += 1

    def show(self, fighters: dict[int, Fighter], now_s: float) -> None:
        """The fighters' bodies as shown this tick, to judge the limbs on (once tracked)."""
        if not self.limbs.trackers:
            return
        for fid, f in fighters.items():
            c = f.character
            shape = self._shapes.get(c.name)
            if shape is None:
                shape = self._shapes[c.name] = hits.shape_of(c.skeleton.names, c.height_m)
            self.spar.show(fid, shape, f.joints_world(now_s))

    def set_autonomous(self, on: bool, fighters: dict[int, Fighter], now_s: float) -> None:
        """Autonomy on (each fighter waits a full interval first) or paused."""
        if on and not self.autonomous:
            for fid in fighters:
                self.autonomy.start(fid, now_s)
        self.autonomous = on

    def attack(
        self, fid: int, fighter: Fighter, busy: bool, head_m: NDArray[np.float64] | None,
        now_s: float,
    ) -> tuple[str, str] | None:  # fmt: skip
        """(order, why) the fighter gives itself now in autonomous mode, or None."""
        if not self.autonomous or busy or fighter.state != State.GUARD:
            return None
        hands = {
            name: s.pos_m
            for name, s in self.limbs.state(now_s).items()
            if name.startswith("hand") and s.tracking == "ok" and s.pos_m is not None
        }
        return self.autonomy.decide(fid, now_s, opening(head_m, hands))


def _stance(f: Fighter, busy: bool) -> str | None:
    """How ``f`` can defend now: "guard" (any defence), "stepping" (a block over the step)
    or None (striking, or a strike being prepared)."""
    if busy:
        return None
    if f.state == State.GUARD:
        return "guard"
    return "stepping" if f.state == State.MOVING and f.stepping() else None
