"""Which ``Host`` headers the server answers: the defence against DNS rebinding.

A page on ``evil.example`` can make its own name resolve to 127.0.0.1 once it has
loaded; the browser then sends it, as same-origin requests (``Origin`` and ``Host``
both ``evil.example:8000``), to this server: the same-origin rule passes, and the page
reads the state and opens the WebSockets. Only the ``Host`` header gives it away, so
requests and WebSocket handshakes naming any other host than this server's are
answered 400 (Starlette's ``TrustedHostMiddleware``, which handles WebSocket scopes
through uvicorn's ``websocket.http.response`` extension) and counted.

Served by default: the bound address, ``localhost``, 127.0.0.1, ::1 and this machine's
name, with any port; ``allowed_hosts`` adds names (``*.lab.example`` patterns) or turns
the check off (``*``). Bound to every interface (0.0.0.0 or ::), the server also
answers any IP address: a literal address cannot be rebound to another machine, and
the room's headsets reach it by whichever address their network gives it.
"""

from __future__ import annotations

import ipaddress
import socket
from collections.abc import Callable

from starlette.middleware.trustedhost import TrustedHostMiddleware

from sparring.server.config import Config
from sparring.server.output.limits import ASGIApp, Receive, Scope, Send
from sparring.server.output.security import header, websocket_source

WILDCARDS = ("", "0.0.0.0", "::")
_PASSED = "sparring.host_ok"  # set in the scope by the inner app: the host was allowed


def _bracketed(host: str) -> str:
    """IPv6 literals as they appear in a Host header."""
    return f"[{host}]" if ":" in host and not host.startswith("[") else host


def machine_names() -> list[str]:
    """This machine's own names (no lookups that could wait on DNS)."""
    name = socket.gethostname().lower()
    short = name.split(".")[0]
    return sorted({name, short, f"{short}.local"} - {""})


def allowed_hosts(cfg: Config) -> list[str]:
    """The Host names (no ports) this server answers, for ``TrustedHostMiddleware``."""
    names = {"localhost", "127.0.0.1", "[::1]", *machine_names(), *cfg.allowed_hosts}
    if cfg.host not in WILDCARDS:
        names.add(cfg.host.lower())
    return sorted(_bracketed(n) for n in names)


def ip_literal(host_header: str) -> bool:
    """Whether a Host header value is an IP address (with or without a port)."""
    host = host_header.strip()
    if host.startswith("["):
        host = host[1 : host.find("]")]
    elif host.count(":") == 1:
        host = host.partition(":")[0]
    try:
        ipaddress.ip_address(host)
    except ValueError:
        return False
    return True


class AllowedHosts:
    """ASGI middleware: other hosts than ``hosts`` get 400, counted per source."""

    def __init__(
        self,
        app: ASGIApp,
        hosts: list[str],
        on_reject: Callable[[str, str, str], None],
        any_ip: bool = False,
    ) -> None:
        self.app = app
        self.on_reject = on_reject
        self.any_ip = any_ip
        self.check = TrustedHostMiddleware(self._passed, allowed_hosts=hosts, www_redirect=False)

    async def _passed(self, scope: Scope, receive: Receive, send: Send) -> None:
        scope[_PASSED] = True
        await self.app(scope, receive, send)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket") or self._literal_ok(scope):
            await self.app(scope, receive, send)
            return
        await self.check(scope, receive, send)
        if not scope.get(_PASSED):
            self._count(scope)

    def _literal_ok(self, scope: Scope) -> bool:
        return self.any_ip and ip_literal(_host(scope))

    def _count(self, scope: Scope) -> None:
        path = str(scope.get("path", ""))
        source = "http"
        if scope["type"] == "websocket":
            source = websocket_source(path)
        self.on_reject(source, "bad-host", f"Host {_host(scope)[:100]!r} {path[:100]}")


def _host(scope: Scope) -> str:
    return header(scope, b"host") or ""
