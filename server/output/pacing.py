"""New connections let in a few per tick, so a burst of them cannot make a tick late.

The tick shares the event loop with the web edge. asyncio runs every ready socket's
callback in a loop turn before a due timer, so when a hundred viewers connect at once
their handshakes (reading the request head, the WebSocket upgrade, the ASGI call, the
hello) run back to back: about 0.45 ms each here, 30-40 per loop turn, and the tick that
was due waited 20-50 ms (issue 14, ``sparring bench soak --viewers 100``).

``HandshakePacer`` bounds that work. A new connection is read at once while fewer than
``per_tick`` have been let in since the last tick; after that its reading is paused (the
kernel keeps its bytes) until a later tick lets it in. The tick loop calls ``release``
right after each tick, so the handshakes let in run in the time before the next
deadline: ``per_tick`` of them cost a few milliseconds of a 16.7 ms period. A hundred
viewers are all in within about ``100 / per_tick`` ticks (0.2 s at 60 Hz).

Only the first read of a connection is paced; once in, a connection is never paused here.
"""

from __future__ import annotations

import asyncio
from collections import deque
from dataclasses import dataclass

PER_TICK = 8  # connections let in per tick: 8 x 0.45 ms of a 16.7 ms period


@dataclass
class PacingStats:
    paced: int = 0  # connections that waited for a tick before being read
    waiting_max: int = 0  # the longest queue seen
    dropped: int = 0  # closed (by the peer or the guard) while waiting


class HandshakePacer:
    """At most ``per_tick`` new connections read between two calls to ``release``."""

    def __init__(self, per_tick: int = PER_TICK) -> None:
        if per_tick < 1:
            raise ValueError(f"per_tick must be >= 1, got {per_tick}")
        self.per_tick = per_tick
        self.stats = PacingStats()
        self._allowance = per_tick
        self._waiting: deque[asyncio.Transport] = deque()

    @property
    def waiting(self) -> int:
        return len(self._waiting)

    def hold(self, transport: asyncio.Transport) -> None:
        """Called as a connection is made: read it now, or pause it until a later tick."""
        # Allowance left means none waits: ``release`` keeps some only once the queue is empty.
        if self._allowance > 0:
            self._allowance -= 1
            return
        # Paused before asyncio adds its reader (connection_made runs first): nothing is read.
        transport.pause_reading()
        self._waiting.append(transport)
        self.stats.paced += 1
        self.stats.waiting_max = max(self.stats.waiting_max, len(self._waiting))

    def release(self) -> None:
        """Called after each tick: a new allowance, the oldest waiting connections read first."""
        self._allowance = self.per_tick
        while self._allowance > 0 and self._waiting:
            transport = self._waiting.popleft()
            if transport.is_closing():
                self.stats.dropped += 1
                continue
            self._allowance -= 1
            transport.resume_reading()

    def summary(self) -> dict[str, int]:
        """For ``/api/health``."""
        return {
            "per_tick": self.per_tick,
            "waiting": self.waiting,
            "paced": self.stats.paced,
            "waiting_max": self.stats.waiting_max,
            "dropped_waiting": self.stats.dropped,
        }
