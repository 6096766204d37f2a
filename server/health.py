"""Whether the server's inputs are healthy: the rule behind ``/api/health``'s ``status``.

``status`` is "degraded" while the head's tracker is silent or a VRPN session is down,
"ok" otherwise. The head's tracker counts as configured when a VRPN tracker is, when the
simulated user runs, or once any source has sent a head sample (an OSC or DTrack port is
open by default with nothing behind it: a server waiting for its first tracker is not
degraded, one whose tracker stopped is). Silent: no head sample for longer than the
tracking's ``lost_after_s``, the same stale time after which the fighter loses the head.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from sparring.server.config import Config
from sparring.server.input.sources import SourceStats


@dataclass(frozen=True)
class Inputs:
    """What health needs to know of the inputs at ``now_s`` (server seconds)."""

    cfg: Config
    sources: Sequence[SourceStats]
    head_sample_s: float | None  # the last head sample received, from any source
    replay: bool  # the simulated user is on
    now_s: float


def head_expected(i: Inputs) -> bool:
    return bool(i.cfg.vrpn) or i.replay or i.head_sample_s is not None


def degraded_reasons(i: Inputs) -> list[str]:
    """Why the inputs are degraded, one line each; empty when all is well."""
    reasons = [f"{s.name} disconnected" for s in i.sources if _session(s) and not s.connected]
    if head_expected(i):
        stale_s = i.cfg.tracking.lost_after_s
        if i.head_sample_s is None:
            reasons.append("no head sample yet")
        elif i.now_s - i.head_sample_s > stale_s:
            age = i.now_s - i.head_sample_s
            reasons.append(f"no head sample for {age:.1f} s (stale after {stale_s:g} s)")
    return reasons


def _session(s: SourceStats) -> bool:
    """Sources with a connection that can be down (VRPN over TCP)."""
    return s.transport == "tcp"


def summary(i: Inputs) -> dict[str, Any]:
    """The health fields about inputs: status, its reasons, the head's age, each source."""
    reasons = degraded_reasons(i)
    age = None if i.head_sample_s is None else max(0.0, i.now_s - i.head_sample_s)
    return {
        "status": "degraded" if reasons else "ok",
        "degraded": reasons,
        "head_sample_age_s": age,
        "inputs": [s.summary(i.now_s) for s in i.sources],
    }
