"""The user strikes back: incoming strikes and touches on the fighters, per limb sample.

Every accepted sample of a hand or foot is judged against every fighter's body as the
last tick showed it: on its way (``defence.incoming``: an event ``strike_incoming`` once
per strike) and touching (``defence.hits``: ``fighter_hit`` on the head, trunk or legs,
``strike_blocked`` on an arm). A touch counts when the limb arrives at
``MIN_HIT_SPEED_M_S`` or more (a hand resting on the fighter's shoulder is not a blow),
and the next one only after the limb has left the body by ``RELEASE_M``; a blow met by a
forearm is blocked, and the same limb touching the body within ``BLOCKED_S`` after is that
blow still (a tracked hand may pass through the forearm: a real one would be stopped).
``SparCounts`` keeps the totals per fighter, both ways (``GET /api/state``'s ``spar``);
the partner adds the defences and the fighter's own strikes to them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from sparring.protocol.messages import Event
from sparring.server.behaviour.limbs import LimbHistory
from sparring.server.defence import hits, incoming

MIN_HIT_SPEED_M_S = 1.0
RELEASE_M = 0.05
BLOCKED_S = 0.3  # after a block, the same limb's touches are that blow, stopped


@dataclass
class SparCounts:
    """What happened between the user and one fighter since start: the user's strikes seen
    coming, landed by zone and blocked; the fighter's defences started and skipped; and the
    fighter's own strikes that hit or missed the user (``contact`` events' ``hit``)."""

    incoming: int = 0
    hits_taken: dict[str, int] = field(default_factory=lambda: {"head": 0, "trunk": 0, "leg": 0})
    blocked: int = 0
    hits_given: int = 0
    misses_given: int = 0
    defences: dict[str, int] = field(default_factory=lambda: {"started": 0, "skipped": 0})

    def summary(self) -> dict[str, object]:
        return {"incoming": self.incoming, "hits_taken": dict(self.hits_taken),
                "blocked": self.blocked, "hits_given": self.hits_given,
                "misses_given": self.misses_given, "defences": dict(self.defences)}  # fmt: skip


@dataclass
class _Body:
    shape: hits.BodyShape
    gpos_m: NDArray[np.float64]  # (J, 3) the pose last shown, world


class SparWatch:
    """Judges the user's limbs against the fighters; events come out of ``on_limb``."""

    def __init__(self) -> None:
        self.bodies: dict[int, _Body] = {}
        self.counts: dict[int, SparCounts] = {}
        self._watch: dict[int, incoming.IncomingWatch] = {}
        self._touching: set[tuple[int, str]] = set()
        self._blocked_s: dict[tuple[int, str], float] = {}
        self.threats: list[tuple[int, incoming.Threat]] = []  # new ones, for the defender

    def show(self, fid: int, shape: hits.BodyShape, gpos_m: NDArray[np.float64]) -> None:
        """Fighter ``fid``'s joints ``(J, 3)`` as this tick shows them."""
        self.bodies[fid] = _Body(shape, gpos_m)
        self.tally(fid)
        self._watch.setdefault(fid, incoming.IncomingWatch())

    def tally(self, fid: int) -> SparCounts:
        """Fighter ``fid``'s counts, to add to (made on first use)."""
        return self.counts.setdefault(fid, SparCounts())

    def summary(self, fid: int) -> dict[str, object]:
        """Fighter ``fid``'s counts as ``/api/state`` shows them (zeros before any)."""
        return self.counts.get(fid, SparCounts()).summary()

    def targets_m(self, fid: int) -> NDArray[np.float64]:
        """``(2, 3)`` the fighter's head centre and trunk (mid-spine), world."""
        b = self.bodies[fid]
        trunk = 0.5 * (b.gpos_m[b.shape.a[0]] + b.gpos_m[b.shape.b[0]])
        return np.stack((hits.head_centre(b.shape, b.gpos_m), trunk))

    def on_limb(
        self, limb: str, t_s: float, limb_h: LimbHistory, head_h: LimbHistory
    ) -> list[Event]:
        """Events caused by the limb's newest sample (at ``t_s``)."""
        since = t_s - incoming.WINDOW_S
        t, pos = limb_h.recent(since)
        th, ph = head_h.recent(since)
        ty, yaw = head_h.recent_yaw(since)
        body = incoming.body_velocity(
            pos[-1],
            ph[-1] if len(ph) else pos[-1],
            incoming.velocity(th, ph),
            incoming.rate(ty, yaw),
        )
        own = incoming.velocity(t, pos)  # world frame: the speed a blow lands at
        events: list[Event] = []
        now = incoming.LimbNow(limb, t_s, pos[-1], own - body)
        for fid in self.bodies:
            events += self._judge(fid, now, own)
        return events

    def _judge(
        self, fid: int, now: incoming.LimbNow, world_vel: NDArray[np.float64]
    ) -> list[Event]:
        out = []
        threat = self._watch[fid].update(now, self.targets_m(fid))
        if threat is not None:
            self.counts[fid].incoming += 1
            self.threats.append((fid, threat))
            out.append(_incoming_event(fid, threat))
        touched = self._touch(fid, now.limb, now.pos_m, world_vel)
        key = (fid, now.limb)
        if touched is not None and touched.zone != "arm":
            if now.t_s - self._blocked_s.get(key, -np.inf) < BLOCKED_S:
                touched = None
        elif touched is not None:
            self._blocked_s[key] = now.t_s
        if touched is not None:
            out.append(self._touch_event(fid, now.limb, now.t_s, touched, world_vel))
        return out

    def _touch(
        self, fid: int, limb: str, pos: NDArray[np.float64], vel: NDArray[np.float64]
    ) -> hits.Touch | None:
        b, key = self.bodies[fid], (fid, limb)
        if key in self._touching:
            if hits.touch(b.shape, b.gpos_m, pos, hits.LIMB_RADIUS_M + RELEASE_M) is None:
                self._touching.discard(key)
            return None
        found = hits.touch(b.shape, b.gpos_m, pos)
        if found is None or float(np.linalg.norm(vel)) < MIN_HIT_SPEED_M_S:
            return None
        self._touching.add(key)
        return found

    def _touch_event(
        self, fid: int, limb: str, t_s: float, t: hits.Touch, vel: NDArray[np.float64]
    ) -> Event:
        counts = self.counts[fid]
        if t.zone == "arm":
            counts.blocked += 1
        else:
            counts.hits_taken[t.zone] += 1
        kind = "strike_blocked" if t.zone == "arm" else "fighter_hit"
        extra = {"limb": limb, "zone": t.zone, "speed_m_s": float(np.linalg.norm(vel)),
                 "direction": [float(v) for v in vel]}  # fmt: skip
        return Event(kind, t_s, fighter_id=fid, extra=extra)


def _incoming_event(fid: int, th: incoming.Threat) -> Event:
    extra = {
        "limb": th.limb, "target": th.target, "time_to_contact_s": th.time_to_contact_s,
        "closing_m_s": th.closing_m_s, "miss_m": th.miss_m,
        "aim_m": [float(v) for v in th.aim_m],
    }  # fmt: skip
    return Event("strike_incoming", th.t_s, fighter_id=fid, extra=extra)
