"""The headset tracker edge: what authenticated ``/ws/tracker`` sockets send -> samples.

The socket (``server/output/tracker.py``) owns the connection, its token and its limits;
this edge owns what is shared by every tracker socket: the "xr" source in ``/api/health``,
the rejects, and which socket is the tracker now.

- One tracker at a time: a socket that authenticates takes over from the one before it
  (a reloaded page, a headset reconnecting after its Wi-Fi dropped); the one before is
  closed when it next sends, its message unused.
  Two headsets sending one head at once would only make the fighter's head jump.
- "connected" in health: a tracker socket is authenticated and open.
- ``packets``: messages from the tracker socket, good or bad; ``rejected``: those refused.
  Sockets refused for want of a token count in the rejects (``unauthorized``,
  ``auth-timeout``), not in the source's numbers: they never were the tracker.
- Each message's samples are stamped with the server's arrival time and the page's XR
  frame time, the head named as the tracking's head body, and handed to ``on_sample``.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

from sparring.server.input import xr
from sparring.server.input.rejects import RejectCounter
from sparring.server.input.samples import PoseSample
from sparring.server.input.sources import SourceStats
from sparring.server.ratelog import RateLimiter

logger = logging.getLogger(__name__)


class XrInput:
    """Samples from the tracker socket to ``on_sample``; ``clock``: server seconds."""

    def __init__(
        self,
        on_sample: Callable[[PoseSample], None],
        rejects: RejectCounter,
        *,
        head_body: str,
        clock: Callable[[], float],
        on_tracker: Callable[[], None] | None = None,
    ) -> None:
        """``on_tracker``: called each time a socket becomes the tracker."""
        self.on_sample = on_sample
        self.rejects = rejects
        self.clock = clock
        self.names = {"head": head_body}  # hands keep their XR names
        self.stats = SourceStats(xr.SOURCE, "websocket")
        self.tracker: object | None = None  # the socket sending now
        self.limiter = RateLimiter()
        self.on_tracker = on_tracker

    def take_over(self, socket: object) -> None:
        """``socket`` is the tracker from now on (the one before it is told on its next send)."""
        self.tracker = socket
        self.stats.connected = True
        if self.on_tracker is not None:
            self.on_tracker()

    def release(self, socket: object) -> None:
        """``socket`` closed: no tracker, unless another has taken over meanwhile."""
        if self.tracker is socket:
            self.tracker = None
            self.stats.connected = False

    def reject(self, reason: str, detail: object) -> None:
        """Count one refused message of the tracker (and log it at DEBUG)."""
        self.refuse(reason, detail)
        self.stats.reject()

    def refuse(self, reason: str, detail: object) -> None:
        """Count a refused socket (no token): a reject, but nothing the tracker sent."""
        self.rejects.reject(xr.SOURCE, reason)
        logger.debug("xr reject (%s): %s", reason, detail)

    def message(self, text: str | None) -> xr.ParseError | None:
        """One message of the tracker socket: its samples enqueued, or the error (counted)."""
        now = self.clock()
        self.stats.packet(now)
        try:
            parsed = xr.parse_message(text)
            if isinstance(parsed, xr.Auth):
                raise xr.ParseError("unexpected-auth", "already authenticated: send poses")
        except xr.ParseError as exc:
            self.reject(exc.reason, exc)
            return exc
        for sample in xr.samples(parsed, now, self.names):
            self.on_sample(sample)
        return None

    def closed_for(self, reason: str, client: object) -> None:
        """A tracker socket closed for misbehaving: logged, at most once a minute per reason."""
        self.rejects.reject(xr.SOURCE, f"{reason}-closed")
        self.limiter.log(logger, logging.WARNING, reason, "tracker %s closed: %s", client, reason)
