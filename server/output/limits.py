"""Size and rate limits for the web edge: request bodies, WebSocket floods, stream buffers.

A body larger than ``max_bytes`` is answered 413 from its ``Content-Length`` alone,
before any of it is read; a chunked body is counted as it arrives and cut off at the
limit. A client that sends WebSocket messages faster than a token bucket allows is
told so (or dropped, for viewers, who have nothing to say) instead of costing the tick.

Stream connections get small send buffers: the stream's slot keeps only the newest frame
for a slow viewer, but only once its sends block; with Linux's autotuned socket buffers
(up to ``tcp_wmem`` max, 4 MiB) a viewer reading slowly would first be sent a minute of
stale frames. With ``STREAM_SNDBUF`` it is a fraction of a second behind at most.
"""

from __future__ import annotations

import asyncio
import logging
import socket
import time
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

from starlette.exceptions import HTTPException

logger = logging.getLogger(__name__)

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]
OnReject = Callable[[str, str, str], None]  # (source, reason, detail)


class TooLargeError(HTTPException):
    """Raised from ``receive`` when a chunked body passes the limit (FastAPI lets it through)."""

    def __init__(self, max_bytes: int) -> None:
        super().__init__(413, f"request body larger than {max_bytes} bytes")


def _content_length(scope: Scope) -> int | str | None:
    """The declared length, None if absent, or "bad" if it is not a decimal number."""
    for name, value in scope.get("headers", ()):
        if name == b"content-length":
            text = value.decode("latin-1").strip()
            return int(text) if text.isdigit() and len(text) <= 18 else "bad"
    return None


class BodyLimit:
    """ASGI middleware: HTTP request bodies of at most ``max_bytes``."""

    def __init__(self, app: ASGIApp, max_bytes: int, on_reject: OnReject) -> None:
        self.app = app
        self.max_bytes = max_bytes
        self.on_reject = on_reject

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = _content_length(scope)
        if declared == "bad":
            self.on_reject("http", "bad-content-length", scope.get("path", ""))
            await _plain(send, 400, "Content-Length must be a decimal number")
            return
        if isinstance(declared, int) and declared > self.max_bytes:
            self.on_reject("http", "body-too-large", f"{declared} bytes declared")
            await _plain(send, 413, f"request body larger than {self.max_bytes} bytes")
            return
        await self.app(scope, self._counting(receive), send)

    def _counting(self, receive: Receive) -> Receive:
        seen = 0

        async def counted() -> Message:
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.max_bytes:
                    self.on_reject("http", "body-too-large", f"more than {seen} bytes sent")
                    raise TooLargeError(self.max_bytes)
            return message

        return counted


async def _plain(send: Send, status: int, text: str) -> None:
    body = ('{"detail": "' + text.replace('"', "'") + '"}').encode()
    await send(
        {
            "type": "http.response.start",
            "status": status,
            "headers": [
                (b"content-type", b"application/json"),
                (b"content-length", str(len(body)).encode()),
                (b"connection", b"close"),
            ],
        }
    )
    await send({"type": "http.response.body", "body": body})


class TokenBucket:
    """At most ``rate_hz`` events a second on average, bursts of ``burst``.

    ``clock`` is injectable so the rule can be tested without sleeping.
    """

    def __init__(
        self, rate_hz: float, burst: int, clock: Callable[[], float] = time.monotonic
    ) -> None:
        if rate_hz <= 0 or burst < 1:
            raise ValueError(f"need rate_hz > 0 and burst >= 1, got {rate_hz}, {burst}")
        self.rate_hz, self.burst, self.clock = rate_hz, burst, clock
        self._tokens = float(burst)
        self._last_s = clock()

    def allow(self) -> bool:
        """Take one token if there is one."""
        now = self.clock()
        self._tokens = min(self.burst, self._tokens + (now - self._last_s) * self.rate_hz)
        self._last_s = now
        if self._tokens >= 1.0:
            self._tokens -= 1.0
            return True
        return False


STREAM_SNDBUF = 16384  # bytes of kernel send buffer per viewer (Linux doubles it)
STREAM_WRITE_HIGH = 8192  # bytes asyncio buffers before the send awaits


STALLED_AFTER_S = 10.0  # a viewer whose socket takes nothing for this long is dropped
FLUSH_GRACE_S = 3.0  # after the handler ends, unsent bytes left this long: abort


class StalledError(Exception):
    """Raised by a stream handler whose client took nothing for ``STALLED_AFTER_S``."""


def _transport(send: Send) -> Any:
    """The transport behind uvicorn's ``send`` (its protocol's bound method), or None."""
    return getattr(getattr(send, "__self__", None), "transport", None)


def bound_send_buffers(transport: Any) -> bool:
    """Shrink a connection's send buffers; False if that could not be done."""
    if transport is None:
        return False
    try:
        transport.set_write_buffer_limits(high=STREAM_WRITE_HIGH)
        sock = transport.get_extra_info("socket")
        if sock is not None:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, STREAM_SNDBUF)
    except (AttributeError, OSError, ValueError) as exc:
        logger.debug("could not bound a stream connection's buffers: %s", exc)
        return False
    return True


class StreamBuffers:
    """ASGI middleware for the stream WebSocket: small send buffers, stalled peers aborted.

    uvicorn hands the app its protocol's bound ``send``, through which the transport is
    reached; only middleware outside Starlette's exception layer sees that ``send``, so
    this one is added last (outermost). A stalled peer's connection is aborted, not
    closed: closing waits to flush data the peer will never read, and so would hold the
    connection (and the server's shutdown, which waits for every connection) forever.
    """

    def __init__(self, app: ASGIApp, path: str = "/ws/stream") -> None:
        self.app = app
        self.path = path

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "websocket" or scope.get("path") != self.path:
            await self.app(scope, receive, send)
            return
        transport = _transport(send)
        bound_send_buffers(transport)
        try:
            await self.app(scope, receive, send)
        except StalledError as exc:
            logger.info("stream client aborted: %s", exc)
            if transport is not None:
                transport.abort()
        finally:
            if transport is not None:  # e.g. ended by the server's shutdown, peer stalled
                asyncio.get_running_loop().call_later(FLUSH_GRACE_S, _abort_if_stuck, transport)


def _abort_if_stuck(transport: Any) -> None:
    if transport.get_write_buffer_size() > 0:
        logger.info("stream connection aborted: its peer took nothing for %g s", FLUSH_GRACE_S)
        transport.abort()
