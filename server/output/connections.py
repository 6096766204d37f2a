"""How many connections the web edge holds, and for how long: the fd budget and timeouts.

Every TCP connection costs a file descriptor. Once a process has none left, ``accept``
fails (EMFILE), asyncio stops accepting for a second at a time and logs a traceback per
attempt, and viewers, the API and the supervisor are locked out by connections that
never sent a byte (issue 14). So:

- At most ``max_connections`` connections are held at once, a number read off the fd
  limit (``RLIMIT_NOFILE``'s soft limit) at start: what is in use then, plus a reserve
  for files, pipes and connections still being accepted, is kept back (``safe_max``). A
  configured cap above it is refused at start. A connection over the cap is answered
  503 and closed at once, and counted.
- A connection must send a complete request head within ``header_timeout_s`` of
  opening, or of its previous response (slow or silent clients); between requests it may
  idle for ``keep_alive_s`` (uvicorn's keep-alive timeout).
- uvicorn is configured, not replaced: its h11 protocol is subclassed to add the cap and
  the head timer, and its accept backlog is kept small, because asyncio accepts up to
  ``backlog`` sockets per loop turn before any of them can be refused (the kernel's
  listen queue, which costs no descriptors, is lengthened once serving).
"""

from __future__ import annotations

import asyncio
import errno
import logging
import os
import resource
import socket
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, ClassVar

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol
from uvicorn.server import ServerState

from sparring.server.config import Config, ConfigError
from sparring.server.output.pacing import HandshakePacer
from sparring.server.ratelog import RateLimiter, limit_loggers

logger = logging.getLogger(__name__)

BACKLOG = 32  # sockets asyncio accepts per loop turn
LISTEN_QUEUE = 1024  # connections the kernel holds for us until accepted: no fds of ours
# Accepted sockets are refused two or three loop turns after accept, so up to about four
# backlogs are open above the cap; the rest is for static files, logs and pipes.
RESERVE_FDS = 4 * BACKLOG + 32
OVER_CAP_REPLY = (
    b"HTTP/1.1 503 Service Unavailable\r\ncontent-type: text/plain\r\n"
    b"content-length: 21\r\nconnection: close\r\n\r\ntoo many connections\n"
)
# uvicorn warns once per bad request ("Invalid HTTP request received."), asyncio per failure.
NOISY_LOGGERS = ("uvicorn.error", "asyncio")
OUT_OF_FDS = (errno.EMFILE, errno.ENFILE, errno.ENOBUFS, errno.ENOMEM)


def fd_limit() -> int:
    """This process's soft ``RLIMIT_NOFILE``: the descriptors it may hold."""
    soft, _hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    return soft if soft != resource.RLIM_INFINITY else 1 << 20


def fds_in_use() -> int:
    """Descriptors open now (Linux and the BSDs list them; elsewhere a probe of each)."""
    for folder in ("/proc/self/fd", "/dev/fd"):
        try:
            return len(os.listdir(folder)) - 1  # the listing's own descriptor
        except OSError:
            continue
    return sum(_is_open(fd) for fd in range(min(fd_limit(), 65536)))


def _is_open(fd: int) -> bool:
    try:
        os.fstat(fd)
    except OSError:
        return False
    return True


def safe_max(limit: int, in_use: int) -> int:
    """The most connections a process with ``limit`` fds, ``in_use`` of them taken, can hold."""
    return limit - in_use - RESERVE_FDS


@dataclass(frozen=True)
class Budget:
    fd_limit: int
    fds_at_start: int
    max_connections: int


def budget(cfg: Config, limit: int | None = None, in_use: int | None = None) -> Budget:
    """The connection cap for this process; ConfigError if ``max_connections`` cannot be held."""
    limit = fd_limit() if limit is None else limit
    in_use = fds_in_use() if in_use is None else in_use
    safe = safe_max(limit, in_use)
    why = f"the fd limit (RLIMIT_NOFILE) is {limit}, {in_use} in use, {RESERVE_FDS} kept back"
    if safe < 1:
        raise ConfigError(f"max_connections: no connection fits: {why}; raise ulimit -n")
    if cfg.max_connections > safe:
        raise ConfigError(f"max_connections {cfg.max_connections} is above the safe {safe}: {why}")
    return Budget(limit, in_use, cfg.max_connections or safe)


@dataclass
class ConnectionStats:
    refused: int = 0  # a new connection at the cap with none idle: answered 503 and closed
    evicted: int = 0  # an idle connection closed to make room for a new one
    header_timeouts: int = 0  # no complete request head in time


class ConnectionGuard:
    """The cap, the head timer and their counts, for one uvicorn server.

    At the cap, a new connection takes the place of the one that has waited longest
    without sending a request (idle: no request head yet, or between two requests), so
    connections that only sit there cannot keep anyone out; with none idle (all busy:
    viewers, requests in flight), the new one is refused.
    """

    def __init__(self, budget: Budget, header_timeout_s: float, keep_alive_s: int) -> None:
        self.budget = budget
        self.header_timeout_s = header_timeout_s
        self.keep_alive_s = keep_alive_s
        self.stats = ConnectionStats()
        self.pacer = HandshakePacer()  # its release is called by the tick loop (app.run)
        self.state: ServerState | None = None  # uvicorn's: its set of open connections
        self.idle: dict[GuardedH11Protocol, None] = {}  # oldest first
        self._limiter = RateLimiter()

    @classmethod
    def for_config(cls, cfg: Config) -> ConnectionGuard:
        """The guard ``cfg`` asks for; ConfigError if this process cannot hold its cap."""
        return cls(budget(cfg), cfg.header_timeout_s, cfg.keep_alive_s)

    def uvicorn_options(self) -> dict[str, Any]:
        """The ``uvicorn.Config`` arguments that put this guard in front of every connection."""

        class Guarded(GuardedH11Protocol):
            guard = self

        return {"http": Guarded, "backlog": BACKLOG, "timeout_keep_alive": self.keep_alive_s}

    def admit(self, state: ServerState, transport: asyncio.Transport) -> bool:
        """Whether a new connection may stay: under the cap, or in an idle one's place."""
        self.state = state
        if len(state.connections) < self.budget.max_connections or self._evict(state):
            return True
        self.stats.refused += 1
        transport.write(OVER_CAP_REPLY)
        transport.close()
        self._limiter.log(
            logger, logging.WARNING, "over-cap",
            "refused connections: %d open, all busy, is the cap (max_connections)",
            self.budget.max_connections,
        )  # fmt: skip
        return False

    def _evict(self, state: ServerState) -> bool:
        if not self.idle:
            return False
        oldest = next(iter(self.idle))
        oldest.close_idle()
        state.connections.discard(oldest)  # its place is free now, not after the close
        self.stats.evicted += 1
        return True

    def summary(self) -> dict[str, Any]:
        """For ``/api/health``: the limits and what they have closed."""
        return {
            "open": len(self.state.connections) if self.state is not None else 0,
            "idle": len(self.idle),
            "max": self.budget.max_connections,
            "fd_limit": self.budget.fd_limit,
            "refused": self.stats.refused,
            "evicted": self.stats.evicted,
            "header_timeouts": self.stats.header_timeouts,
            "header_timeout_s": self.header_timeout_s,
            "keep_alive_s": self.keep_alive_s,
            "pacing": self.pacer.summary(),
        }


class GuardedH11Protocol(H11Protocol):
    """uvicorn's h11 protocol with a guard's cap and head timer (``guard`` set per server)."""

    guard: ClassVar[ConnectionGuard]
    _head_timer: asyncio.TimerHandle | None = None
    _refused = False

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        if not self.guard.admit(self.server_state, transport):
            self._refused = True  # never registered: uvicorn's bookkeeping is skipped
            return
        super().connection_made(transport)
        self.guard.pacer.hold(transport)
        self._wait_for_head()

    def connection_lost(self, exc: Exception | None) -> None:
        self._stop_head_timer()
        if not self._refused:
            super().connection_lost(exc)

    def data_received(self, data: bytes) -> None:
        super().data_received(data)
        if self.conn.their_state is not h11.IDLE or self._upgraded():
            self._stop_head_timer()

    def on_response_complete(self) -> None:
        super().on_response_complete()
        if self.conn.their_state is h11.IDLE and not self.transport.is_closing():
            self._wait_for_head()

    def close_idle(self) -> None:
        self._stop_head_timer()
        self.transport.close()

    def _upgraded(self) -> bool:
        return self.transport.get_protocol() is not self  # now a WebSocket's

    def _wait_for_head(self) -> None:
        self._stop_head_timer()
        self._head_timer = self.loop.call_later(self.guard.header_timeout_s, self._no_head)
        self.guard.idle[self] = None

    def _stop_head_timer(self) -> None:
        self.guard.idle.pop(self, None)
        if self._head_timer is not None:
            self._head_timer.cancel()
            self._head_timer = None

    def _no_head(self) -> None:
        self._head_timer = None
        self.guard.idle.pop(self, None)
        if self.transport.is_closing() or self._upgraded():
            return
        if self.conn.their_state is h11.IDLE:
            self.guard.stats.header_timeouts += 1
            self.transport.close()


def widen_listen_queues(servers: Iterable[asyncio.AbstractServer]) -> None:
    """Give listening sockets a long kernel queue, once asyncio has started serving them.

    asyncio uses one number both for the kernel's listen queue and for the sockets it
    accepts per loop turn. The second must stay small (``BACKLOG``: accepted sockets
    hold descriptors until refused); with the first as small, a burst of connections
    overflows the queue and each client waits a SYN retry (1 s, then 3 s) to get in.
    """
    for server in servers:
        for sock in getattr(server, "sockets", ()):
            with socket.socket(fileno=os.dup(sock.fileno())) as same:
                same.listen(LISTEN_QUEUE)


def quiet_edges(loop: asyncio.AbstractEventLoop, limiter: RateLimiter | None = None) -> None:
    """The web edge's failures logged rate-limited: asyncio's and uvicorn's included."""
    limiter = limiter or RateLimiter()
    limit_loggers(NOISY_LOGGERS, limiter)
    quiet_loop_errors(loop, limiter)


def quiet_loop_errors(loop: asyncio.AbstractEventLoop, limiter: RateLimiter) -> None:
    """asyncio's errors as one rate-limited line each, never a traceback per attempt.

    Out of descriptors, asyncio's ``accept`` reports every failed attempt (one per
    pending connection, each loop turn) to the loop's exception handler, whose default
    logs a traceback each time.
    """

    def handle(_loop: asyncio.AbstractEventLoop, context: dict[str, Any]) -> None:
        exc = context.get("exception")
        message = str(context.get("message", "asyncio error"))
        kind = f"{message}: {type(exc).__name__}"
        if isinstance(exc, OSError) and exc.errno in OUT_OF_FDS:
            kind, message = f"accept: errno {exc.errno}", f"{message} (out of file descriptors?)"
        limiter.log(logger, logging.ERROR, kind, "%s: %r", message, exc)

    loop.set_exception_handler(handle)
