"""The simulation: the tracked head, the fighters, orders and strikes, one tick at a time.

No sockets and no clock: the app passes ``now_s`` and feeds samples and commands in;
each ``tick`` returns the frame to stream and the events that happened. Strike
planning (search + adaptation) runs on a ``submit`` callable the app provides (a
worker thread), so a slow plan never holds the tick; the strike starts on the first
tick after its plan is ready (the app ticks once more as soon as a plan is done).
"""

from __future__ import annotations

import contextlib
import itertools
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sparring.protocol import frame as wire
from sparring.protocol.messages import ORDERS, Event
from sparring.server.adapt import fallback
from sparring.server.behaviour import locomotion, views
from sparring.server.behaviour.clips import ClipLibrary
from sparring.server.behaviour.fighter import Fighter, State
from sparring.server.behaviour.partner import Partner
from sparring.server.behaviour.strike import PlanRequest, StrikePlan
from sparring.server.behaviour.tracking import HeadState, HeadTracker
from sparring.server.config import Config
from sparring.server.input.samples import MarkersSample, PoseSample
from sparring.server.motion import quat
from sparring.server.motion.characters import Character

HIT_RADIUS_M = 0.12  # the strike point within this of the real head at contact: a hit
Submit = Callable[[PlanRequest], "Future[StrikePlan]"]


@dataclass(frozen=True)
class Answer:
    """The reply to an order or a character change."""

    accepted: bool
    order_id: int | None = None
    reason: str | None = None


@dataclass
class _Pending:
    order_id: int
    order: str
    target_m: NDArray[np.float64]
    future: Future[StrikePlan] | None  # None until the fighter stands still to plan from
    ordered_s: float
    planned_s: float | None = None


@dataclass
class TickOutput:
    frame: wire.Frame
    events: list[Event] = field(default_factory=list)
    skeleton_changed: list[int] = field(default_factory=list)
    errors: list[tuple[str, Exception]] = field(default_factory=list)  # (where, what raised)


class World:
    def __init__(
        self,
        cfg: Config,
        library: ClipLibrary,
        characters: dict[str, Character],
        submit: Submit,
        now_s: float = 0.0,
    ) -> None:
        self.cfg = cfg
        self.library = library
        self.characters = characters
        self.submit = submit
        # Replays of a recorded session start strikes and swaps at the recorded ticks only.
        self.gate: Callable[[str, int, float], bool] = lambda _kind, _fid, _now: True
        self.tracker = HeadTracker(cfg.tracking)
        hold_s = cfg.tracking.lost_after_s + cfg.tracking.guard_after_s
        self.fighters = {
            f.id: Fighter(f.id, self._character(f.character), library, now_s, None, hold_s)
            for f in cfg.fighters
        }
        self.target_m: NDArray[np.float64] | None = None
        self.frame_id = 0
        self._order_ids = itertools.count(1)
        self._pending: dict[int, _Pending] = {}
        self._replans: dict[int, Future[StrikePlan]] = {}
        self._striking: dict[int, tuple[int, NDArray[np.float64]]] = {}
        self._events: list[Event] = []
        self.partner = Partner(cfg, library, lambda e: self._events.append(e), submit)
        for fighter in self.fighters.values():
            self.partner.defences_for(fighter.character)
        self._skeleton_changed: list[int] = []
        self._errors: list[tuple[str, Exception]] = []
        self.plans_failed = 0  # accepted orders refused because planning failed
        self.strikes_refused = 0  # accepted orders no clip could strike believably
        self._was_lost = True
        self._placed = False
        self._markers: MarkersSample | None = None
        self.last_strike: dict[str, Any] | None = None

    def _character(self, name: str) -> Character:
        if name not in self.characters:
            raise ValueError(f"unknown character {name!r}; known: {sorted(self.characters)}")
        return self.characters[name]

    # -- input -------------------------------------------------------------------

    def offer_sample(self, sample: PoseSample) -> bool:
        """One tracked pose: the head (``head_body``) or a limb; other bodies are ignored."""
        if sample.body != self.cfg.tracking.head_body:
            return self.partner.limb(sample, self.fighters, self.preparing)
        if not self.tracker.offer(sample):
            return False
        self.partner.head(sample)
        return True

    def offer_markers(self, sample: MarkersSample) -> None:
        if sample.pos_m.shape[0]:
            self._markers = sample

    def _target_now(self, now_s: float) -> NDArray[np.float64] | None:
        """Where the strike should land if ordered now: the head, or its markers' centroid."""
        m = self._markers
        if self.cfg.tracking.target_from == "markers":
            fresh = m is not None and now_s - m.t_s <= self.cfg.tracking.lost_after_s
            return np.mean(m.pos_m, axis=0) if fresh and m is not None else None
        return None if self.tracker.pos_m is None else np.array(self.tracker.pos_m)

    def order(self, order: str, now_s: float, fighter_id: int | None = None) -> Answer:
        """A supervisor's order: accepted (the head is frozen as the target) or refused."""
        fid = self._fighter_id(fighter_id)
        reason = self._refusal(order, fid, now_s)
        if reason is not None:
            self._events.append(
                Event("order_refused", now_s, fighter_id=fid, order=order, reason=reason)
            )
            return Answer(False, reason=reason)
        target = self._target_now(now_s)
        assert target is not None
        oid = next(self._order_ids)
        self.target_m = target
        pending = _Pending(oid, order, target, None, now_s)
        self._pending[fid] = pending
        if self.fighters[fid].state != State.MOVING:
            failed = self._submit_plan(fid, pending, now_s)
            if failed is not None:
                return Answer(False, order_id=oid, reason=failed)
        return Answer(True, order_id=oid)

    def _submit_plan(self, fid: int, pending: _Pending, now_s: float) -> str | None:
        """Plan in the frame the strike will start from (a step in progress finishes first).

        None, or why the planner could not take the job (the order is then refused).
        """
        fighter = self.fighters[fid]
        target_root = fighter.to_root_frame(pending.target_m)
        character, pose, order = fighter.character, fighter.pose_root(now_s), pending.order
        try:
            pending.future = self.submit(PlanRequest("plan", character, order, target_root, pose))
        except Exception as exc:  # e.g. the planning process died: refused, not stuck
            return self._plan_failed(fid, pending, exc, now_s)
        pending.planned_s = now_s
        return None

    def _plan_failed(self, fid: int, pending: _Pending, exc: Exception, now_s: float) -> str:
        if isinstance(exc, fallback.RefusedError):  # judged, not broken: the order's answer
            self.strikes_refused += 1
            return self._drop_pending(fid, pending, f"refused: {exc}", now_s)
        self.plans_failed += 1
        return self._drop_pending(fid, pending, f"planning failed: {_describe(exc)}", now_s)

    def _drop_pending(self, fid: int, pending: _Pending, reason: str, now_s: float) -> str:
        """An accepted order that will not be struck: ``order_refused`` with its reason."""
        self._pending.pop(fid, None)
        self._events.append(
            Event(
                "order_refused",
                now_s,
                fighter_id=fid,
                order=pending.order,
                reason=reason,
                extra={"order_id": pending.order_id},
            )
        )
        return reason

    def preparing(self, fighter_id: int) -> bool:
        """Whether an order for this fighter is accepted but its strike not started yet."""
        return fighter_id in self._pending

    def _fighter_id(self, fighter_id: int | None) -> int:
        return next(iter(self.fighters)) if fighter_id is None else fighter_id

    def _refusal(self, order: str, fid: int, now_s: float) -> str | None:
        if order not in ORDERS:
            return f"unknown order {order!r}; expected one of {', '.join(ORDERS)}"
        if fid not in self.fighters:
            return f"no fighter {fid}"
        if fid in self._pending:
            return "a strike is being prepared"
        if self.tracker.is_lost(now_s) or self._target_now(now_s) is None:
            return "tracking lost: no target"
        return self.fighters[fid].can_strike()

    def set_character(self, name: str, now_s: float, fighter_id: int | None = None) -> Answer:
        fid = self._fighter_id(fighter_id)
        if fid not in self.fighters:
            return Answer(False, reason=f"no fighter {fid}")
        if name not in self.characters:
            return Answer(
                False,
                reason=f"unknown character {name!r}; known: {', '.join(sorted(self.characters))}",
            )
        fighter = self.fighters[fid]
        fighter.set_character(self.characters[name], now_s)
        self.partner.defences_for(fighter.character)
        plan = fighter.playing.plan
        if plan is not None and fid not in self._pending:
            # Mid-strike: the same strike, re-adapted to the new body (the switch cross-fades).
            character = fighter.character
            # Without a planner the strike plays on, retargeted but not re-adapted.
            with contextlib.suppress(Exception):
                self._replans[fid] = self.submit(PlanRequest("replan", character, plan=plan))
        self._skeleton_changed.append(fid)
        self._events.append(
            Event("character_changed", now_s, fighter_id=fid, extra={"character": name})
        )
        return Answer(True)

    # -- tick --------------------------------------------------------------------

    def contacts_due_s(self) -> list[float]:
        """Times (s) of the strike contacts still to come, earliest first."""
        due = (f.contact_due_s() for f in self.fighters.values())
        return sorted(t for t in due if t is not None)

    def tick(self, now_s: float) -> TickOutput:
        """One step. A fighter whose step raises goes back to guard and the others go on;
        what raised is in ``errors``. The frame id advances even if the frame fails."""
        try:
            head = self.tracker.state(now_s)
            self._tracking_events(now_s, head.tracking == "lost")
            self.partner.collect_defences()
            for fid, fighter in self.fighters.items():
                try:
                    self._tick_fighter(fid, fighter, head, now_s)
                except Exception as exc:
                    self._errors.append((f"fighter {fid}", exc))
                    self._back_to_guard(fid, fighter, exc, now_s)
            frame = self._frame(now_s)
            self.partner.show(self.fighters, now_s)
            out = TickOutput(frame, self._events, self._skeleton_changed, self._errors)
            self._events, self._skeleton_changed, self._errors = [], [], []
            return out
        finally:
            self.frame_id = (self.frame_id + 1) % (1 << 32)

    def _tick_fighter(self, fid: int, fighter: Fighter, head: HeadState, now_s: float) -> None:
        self.partner.start_defence(fid, fighter, fid in self._pending, now_s)
        self._attack(fid, fighter, now_s)
        self._start_ready_strike(fid, fighter, now_s)
        self._swap_ready_replan(fid, fighter, now_s)
        for what in fighter.update(now_s, head, hold=fid in self._pending):
            self._strike_event(fid, fighter, what, now_s)

    def _attack(self, fid: int, fighter: Fighter, now_s: float) -> None:
        """Autonomous mode: the fighter's own order, through the supervisor's rules."""
        choice = self.partner.attack(fid, fighter, fid in self._pending, self.tracker.pos_m, now_s)
        if choice is None:
            return
        order, why = choice
        answer = self.order(order, now_s, fid)
        extra = {"why": why, "accepted": answer.accepted, "order_id": answer.order_id}
        self._events.append(Event("autonomous_order", now_s, fighter_id=fid, order=order,
                                  reason=answer.reason, extra=extra))  # fmt: skip

    def set_autonomous(self, on: bool, now_s: float) -> Answer:
        """The supervisor turns autonomous mode on or pauses it."""
        self.partner.set_autonomous(on, self.fighters, now_s)
        self._events.append(Event("autonomy", now_s, extra={"on": on}))
        return Answer(True)

    def _back_to_guard(self, fid: int, fighter: Fighter, exc: Exception, now_s: float) -> None:
        """After a failed step: its order refused, no strike running, the fighter in guard."""
        pending = self._pending.get(fid)
        if pending is not None:
            self._drop_pending(fid, pending, f"tick failed: {_describe(exc)}", now_s)
        self._striking.pop(fid, None)
        self._replans.pop(fid, None)
        fighter.back_to_guard(now_s)

    def _tracking_events(self, now_s: float, lost: bool) -> None:
        if not lost and not self._placed:
            self._placed = True
            self._place_fighters(now_s)
        if lost != self._was_lost:
            self._events.append(Event("tracking_lost" if lost else "tracking_ok", now_s))
            self._was_lost = lost

    def _place_fighters(self, now_s: float) -> None:
        """The paper's start: each fighter 2 m in front of the user, side by side if several."""
        assert self.tracker.pos_m is not None
        for k, fighter in enumerate(self.fighters.values()):
            root, yaw = locomotion.start_pose(self.tracker.pos_m)
            side = quat.apply(quat.yaw_rotation(yaw), np.array([1.0, 0.0, 0.0]))
            fighter.place(root + side * 1.2 * (k - (len(self.fighters) - 1) / 2), yaw, now_s)

    def _start_ready_strike(self, fid: int, fighter: Fighter, now_s: float) -> None:
        pending = self._pending.get(fid)
        if pending is None or fighter.state == State.MOVING:
            return  # a step finishes first: strikes start from planted feet
        if pending.future is None and self._submit_plan(fid, pending, now_s) is not None:
            return
        if not self.gate("strike_started", fid, now_s):
            return
        assert pending.future is not None
        if not pending.future.done():
            return
        try:
            plan = pending.future.result()
        except Exception as exc:  # a failed plan is one refused order, not a dead tick
            self._plan_failed(fid, pending, exc, now_s)
            return
        del self._pending[fid]
        fighter.start_strike(plan, now_s, 1.0 / self.cfg.rate_hz)
        self._striking[fid] = (pending.order_id, pending.target_m)
        self._events.append(
            Event(
                "strike_started",
                now_s,
                fighter_id=fid,
                order=plan.order,
                target_m=tuple(pending.target_m),
                extra={
                    "order_id": pending.order_id,
                    "clip": plan.clip,
                    "search_ms": plan.search_ms,
                    "adapt_ms": plan.adapt_ms,
                    "reachable": plan.reachable,
                    "latency_ms": (now_s - pending.ordered_s) * 1e3,
                    "passed_over": [r.clip for r in plan.rejected],
                },
            )
        )

    def _swap_ready_replan(self, fid: int, fighter: Fighter, now_s: float) -> None:
        job = self._replans.get(fid)
        if job is None or not job.done() or not self.gate("strike_readapted", fid, now_s):
            return
        del self._replans[fid]
        if job.exception() is None:
            fighter.swap_plan(job.result(), now_s)
            self._events.append(Event("strike_readapted", now_s, fighter_id=fid))

    def _strike_event(self, fid: int, fighter: Fighter, what: str, now_s: float) -> None:
        order_id, target = self._striking.get(fid, (None, None))
        if what == "strike_end":
            self._striking.pop(fid, None)
            self._events.append(
                Event("strike_ended", now_s, fighter_id=fid, extra={"order_id": order_id})
            )
            return
        plan = fighter.playing.plan
        assert plan is not None and target is not None
        point = fighter.joint_world(plan.effector_joint, now_s)
        error = float(np.linalg.norm(point - target))
        head = self.tracker.pos_m
        head_error = float(np.linalg.norm(point - head)) if head is not None else None
        hit = head_error is not None and head_error <= HIT_RADIUS_M
        self.partner.blow_given(fid, hit)
        self.last_strike = {
            "order_id": order_id,
            "order": plan.order,
            "clip": plan.clip,
            "search_ms": plan.search_ms,
            "error_m": error,
            "head_error_m": head_error,
            "hit": hit,
            "t_s": now_s,
        }
        self._events.append(
            Event(
                "contact",
                now_s,
                fighter_id=fid,
                order=plan.order,
                point_m=tuple(point),
                error_m=error,
                extra={
                    "order_id": order_id,
                    "clip": plan.clip,
                    "head_error_m": head_error,
                    "hit": hit,
                    "head_m": None if head is None else list(map(float, head)),
                },
            )
        )

    def _frame(self, now_s: float) -> wire.Frame:
        return views.frame(self, now_s)

    def snapshot(self, now_s: float) -> dict[str, Any]:
        """The state as ``GET /api/state`` shows it (JSON-ready)."""
        return views.snapshot(self, now_s)


def _describe(exc: BaseException) -> str:
    text = str(exc)
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__
