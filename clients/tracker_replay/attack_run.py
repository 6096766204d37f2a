"""The attacker live: its bodies sent at real timing, the fighter's place polled, the truth logged.

The attacker aims each punch at the fighter's head as last read from the server
(``FighterPlace``). Each punch's ground truth goes to the truth file as one JSON line when
its onset is sent (flushed at once), with the times of the replay's clock (seconds from
sample 0) and the onset on the sender's clocks: ``onset_mono_s`` is ``time.monotonic()``
at the onset's place in the send schedule (sample 0's deadline + ``onset_s``), the clock a
server on the same machine runs on (its ``server_time_s`` is that clock minus its start);
``onset_wall_s`` the same instant by ``time.time()``; ``written_mono_s`` when the line was
written, just before the first sample at or after the onset went out.
"""

from __future__ import annotations

import asyncio
import json
import logging
import time
from collections.abc import Mapping
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from sparring.clients.tracker_replay import attacker, sender
from sparring.clients.tracker_replay.fighter_place import FighterPlace

logger = logging.getLogger(__name__)


class TruthLog:
    """Writes each punch once its onset is reached (``out`` None: writes nothing)."""

    def __init__(self, out: TextIO | None, stats: sender.SendStats) -> None:
        self._out = out
        self._stats = stats
        self._written = 0
        self.aimed_live: dict[float, bool] = {}  # punch start_s -> aimed at a state read

    def write_thrown(self, punches: list[attacker.Punch], t_s: float) -> None:
        """Write the punches whose onset is at or before ``t_s`` not written yet."""
        while self._written < len(punches) and punches[self._written].onset_s <= t_s:
            self._write(punches[self._written])
            self._written += 1

    def line(self, punch: attacker.Punch) -> dict[str, Any]:
        """A punch's truth with the sender's clocks at its onset."""
        mono, wall = self._stats.start_mono_s or 0.0, self._stats.start_wall_s or 0.0
        return {
            **punch.truth(),
            "onset_mono_s": mono + punch.onset_s,
            "onset_wall_s": wall + punch.onset_s,
            "written_mono_s": time.monotonic(),
            "aimed_at_state": self.aimed_live.get(punch.start_s, False),
        }

    def _write(self, punch: attacker.Punch) -> None:
        if self._out is not None:
            self._out.write(json.dumps(self.line(punch)) + "\n")
            self._out.flush()


async def run(
    host: str,
    port: int,
    settings: attacker.Settings,
    place: FighterPlace,
    encode: sender.BodiesEncoder,
    *,
    rate_hz: float,
    duration_s: float | None = None,
    truth: TextIO | None = None,
) -> sender.SendStats:
    """Send the attacker until ``duration_s`` (None: until cancelled)."""
    stats = sender.SendStats()
    log = TruthLog(truth, stats)

    def target_at(t_s: float) -> NDArray[np.float64]:
        log.aimed_live[t_s] = place.live
        return place.head_m

    await place.poll_once()  # face the fighter from the first sample when a server answers
    user = attacker.Attacker(settings, target_at)

    def datagram_at(k: int, t_s: float) -> bytes:
        poses: Mapping[str, attacker.Pose] = user.poses_at(t_s)
        log.write_thrown(user.punches, t_s)
        return encode(k, t_s, poses)

    poll = asyncio.create_task(place.run())
    try:
        await sender.send_datagrams(
            host, port, datagram_at, rate_hz=rate_hz, duration_s=duration_s, stats=stats
        )
    finally:
        poll.cancel()
        aimed = sum(log.aimed_live.get(p.start_s, False) for p in user.punches)
        logger.info(
            "punches thrown: %d (%d at the fighter read from the state)", len(user.punches), aimed
        )
    return stats
