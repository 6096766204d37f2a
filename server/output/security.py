"""Who may do what on the web edge: the supervisor token, same-origin only, rejects counted.

- The token is compared in constant time; HTTP carries it as ``Authorization: Bearer``
  (scheme case-insensitive, RFC 9110), the supervisor WebSocket as that header or in a
  ``{"type": "auth"}`` message. The headset tracker's WebSocket takes its own token (or
  the supervisor's) the same two ways (``tracker.py``).
- Cross-origin requests are refused outright (403, no ``Access-Control-Allow-*``
  headers), WebSocket handshakes included: browsers do not apply CORS to WebSockets, so
  without this check any page the supervisor visits could open ``/ws/supervisor``.
  Requests without an ``Origin`` header (curl, Python clients, same-origin GETs) pass;
  the server's own origin is the request's scheme and ``Host``.
"""

from __future__ import annotations

import logging
import secrets
from collections.abc import Callable

from sparring.server.input.rejects import RejectCounter
from sparring.server.output.limits import ASGIApp, Receive, Scope, Send

logger = logging.getLogger(__name__)

PREFLIGHT_HEADERS = [
    (b"access-control-allow-methods", b"GET, POST"),
    (b"access-control-allow-headers", b"authorization, content-type"),
    (b"access-control-max-age", b"600"),
    (b"vary", b"Origin"),
]


def recorder(rejects: RejectCounter) -> Callable[[str, str, str], None]:
    """A reject callback that counts and logs at DEBUG (never per input at warning)."""

    def record(source: str, reason: str, detail: str) -> None:
        rejects.reject(source, reason)
        logger.debug("%s reject (%s): %s", source, reason, detail[:200])

    return record


def token_matches(expected: str, given: object) -> bool:
    """True if ``given`` is the token (constant time; anything not a string is wrong)."""
    if not isinstance(given, str):
        return False
    return secrets.compare_digest(given.encode(), expected.encode())


def bearer_ok(expected: str, authorization: str | None) -> bool:
    """True if an ``Authorization`` header value carries the token as a Bearer credential."""
    if not authorization:
        return False
    scheme, _, credential = authorization.partition(" ")
    return scheme.lower() == "bearer" and token_matches(expected, credential.strip())


def websocket_source(path: str) -> str:
    """The reject source a WebSocket handshake on ``path`` is counted under."""
    if path.startswith("/ws/supervisor"):
        return "supervisor"
    return "xr" if path.startswith("/ws/tracker") else "viewer"


def header(scope: Scope, name: bytes) -> str | None:
    for key, value in scope.get("headers", ()):
        if key == name:
            return str(value.decode("latin-1"))
    return None


def own_origin(scope: Scope) -> str | None:
    """``scheme://host[:port]`` of this server as the client addressed it."""
    host = header(scope, b"host")
    if host is None:
        return None
    secure = scope.get("scheme") in ("https", "wss")
    return f"{'https' if secure else 'http'}://{host.lower()}"


def cross_origin(scope: Scope) -> str | None:
    """The foreign ``Origin`` of a request, or None when same-origin or without one."""
    origin = header(scope, b"origin")
    if origin is None:
        return None
    return None if origin.lower() == own_origin(scope) else origin


class SameOrigin:
    """ASGI middleware: only the server's own origin (or none) may call it."""

    def __init__(self, app: ASGIApp, on_reject: Callable[[str, str, str], None]) -> None:
        self.app = app
        self.on_reject = on_reject

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        foreign = cross_origin(scope)
        if foreign is not None:
            await self._refuse(scope, send, foreign)
            return
        preflight = scope["type"] == "http" and scope["method"] == "OPTIONS"
        if preflight and header(scope, b"origin") is not None:
            await _preflight_ok(send, header(scope, b"origin") or "")
            return
        await self.app(scope, receive, send)

    async def _refuse(self, scope: Scope, send: Send, origin: str) -> None:
        path = str(scope.get("path", ""))
        if scope["type"] == "websocket":
            self.on_reject(websocket_source(path), "cross-origin", origin)
            await send({"type": "websocket.close", "code": 1008})
            return
        self.on_reject("http", "cross-origin", f"{origin} {path}")
        body = b'{"detail": "cross-origin requests are not allowed"}'
        await send(
            {
                "type": "http.response.start",
                "status": 403,
                "headers": [
                    (b"content-type", b"application/json"),
                    (b"content-length", str(len(body)).encode()),
                    (b"vary", b"Origin"),
                ],
            }
        )
        await send({"type": "http.response.body", "body": body})


async def _preflight_ok(send: Send, origin: str) -> None:
    headers = [(b"access-control-allow-origin", origin.encode("latin-1")), *PREFLIGHT_HEADERS]
    await send({"type": "http.response.start", "status": 204, "headers": headers})
    await send({"type": "http.response.body", "body": b""})
