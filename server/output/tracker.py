"""The headset tracker's WebSocket, ``/ws/tracker``: a page in WebXR sends the user's poses.

The wire format is in ``protocol/README.md`` ("The headset tracker"); the messages are
parsed by ``server/input/xr.py`` and used by the edge ``server/input/xr_input.py``.
Rules, per socket:

- Authentication: the tracker token or the supervisor token, as ``Authorization: Bearer``
  at the handshake or in a first message ``{"type": "auth", "token": ...}`` (a browser
  cannot set the header) sent within ``AUTH_TIMEOUT_S``. Anything else: the reply
  ``{"type": "auth", "ok": false, ...}``, close 1008, nothing it sent used. Accepted:
  ``{"type": "auth", "ok": true}``, and the socket is the tracker (one at a time).
- A rejected message gets one reply ``{"type": "error", "reason": ..., "detail": ...}`` and
  is counted; the socket goes on. ``MAX_BAD_IN_ROW`` rejected in a row, with no good one
  between them (a third of a second at 90 Hz), close it (1008): that page is broken.
- Faster than ``tracker_rate_hz`` (bursts of one second's worth): closed (1008), as a
  viewer that floods.
- Replaced by a newer tracker: closed with ``REPLACED`` (4000) when it next sends.

Origin and Host are checked for every WebSocket by the app's middleware
(``security.SameOrigin``, ``hosts.AllowedHosts``), and the connection cap holds for all.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from fastapi import WebSocket, WebSocketDisconnect

from sparring.server.input import xr
from sparring.server.output.limits import TokenBucket
from sparring.server.output.security import bearer_ok, token_matches

if TYPE_CHECKING:
    from sparring.server.app import Server

logger = logging.getLogger(__name__)

AUTH_TIMEOUT_S = 5.0
MAX_BAD_IN_ROW = 30
REPLACED = 4000  # a private close code (4000-4999): the page should not reconnect
REFUSED = {"type": "auth", "ok": False, "reason": "tracker token required"}


async def serve_tracker(server: Server, ws: WebSocket) -> None:
    await ws.accept()
    session = TrackerSession(server, ws)
    try:
        if await session.authenticate():
            server.xr.take_over(session)
            await session.run()
    except (WebSocketDisconnect, RuntimeError, OSError) as exc:
        logger.info("tracker %s left: %s", ws.client, exc)
    finally:
        server.xr.release(session)


class TrackerSession:
    """One tracker socket: its authentication, rate bucket and count of bad messages."""

    def __init__(self, server: Server, ws: WebSocket) -> None:
        self.server, self.ws, self.edge = server, ws, server.xr
        rate = server.cfg.tracker_rate_hz
        self.bucket = TokenBucket(rate, max(1, int(rate)))
        self.bad_in_row = 0

    def _token_ok(self, given: object) -> bool:
        return any(token_matches(t, given) for t in (self.server.tracker_token, self.server.token))

    def _header_ok(self) -> bool:
        header = self.ws.headers.get("authorization")
        return any(bearer_ok(t, header) for t in (self.server.tracker_token, self.server.token))

    async def authenticate(self) -> bool:
        """True once the socket has shown a token (the reply sent); else refused and closed."""
        if self._header_ok() or await self._auth_message():
            await self.ws.send_text(json.dumps({"type": "auth", "ok": True}))
            return True
        return False

    async def _auth_message(self) -> bool:
        try:
            message = await asyncio.wait_for(self.ws.receive(), AUTH_TIMEOUT_S)
        except TimeoutError:
            return await self._refuse("auth-timeout", f"no token within {AUTH_TIMEOUT_S:g} s")
        if message["type"] == "websocket.disconnect":
            return False
        try:
            parsed = xr.parse_message(message.get("text"))
        except xr.ParseError as exc:
            return await self._refuse("unauthorized", exc)
        if isinstance(parsed, xr.Auth) and self._token_ok(parsed.token):
            return True
        return await self._refuse("unauthorized", "no valid token first")

    async def _refuse(self, reason: str, detail: object) -> bool:
        self.edge.refuse(reason, detail)
        with contextlib.suppress(RuntimeError, OSError, WebSocketDisconnect):
            await self.ws.send_text(json.dumps(REFUSED))
        await self._close(1008, "tracker token required")
        return False

    async def run(self) -> None:
        """Take messages until the socket closes or is closed by a rule."""
        while True:
            message = await self.ws.receive()
            if message["type"] == "websocket.disconnect" or not await self._admitted():
                return
            error = self.edge.message(message.get("text"))
            if not await self._answer(error):
                return

    async def _admitted(self) -> bool:
        """Whether a message may be used at all (still the tracker, not flooding)."""
        if self.edge.tracker is not self:
            await self._close(REPLACED, "another tracker took over")
            return False
        if not self.bucket.allow():
            self.edge.closed_for("flood", self.ws.client)
            await self._close(1008, f"messages faster than {self.bucket.rate_hz:g}/s")
            return False
        return True

    async def _answer(self, error: xr.ParseError | None) -> bool:
        """Nothing for a good message; the error for a bad one. False: closed for too many."""
        if error is None:
            self.bad_in_row = 0
            return True
        self.bad_in_row += 1
        if self.bad_in_row >= MAX_BAD_IN_ROW:
            self.edge.closed_for("bad-messages", self.ws.client)
            await self._close(1008, f"{MAX_BAD_IN_ROW} bad messages in a row")
            return False
        await self.ws.send_text(json.dumps(_error_reply(error)))
        return True

    async def _close(self, code: int, reason: str) -> None:
        with contextlib.suppress(RuntimeError, OSError, WebSocketDisconnect):
            await self.ws.close(code, reason)


def _error_reply(error: xr.ParseError) -> Mapping[str, Any]:
    return {"type": "error", "reason": error.reason, "detail": str(error)[:200]}
