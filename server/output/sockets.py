"""The two WebSockets: the read-only stream for viewers and the supervisor's channel.

Viewers: hello, then texts and the newest frame from their slot; anything a viewer
sends is read (so keep-alive pongs still get through), discarded and counted, and a
viewer that keeps sending faster than ``ws_rate_hz`` is closed (1008). A viewer whose
socket takes nothing for ``limits.STALLED_AFTER_S`` is dropped and its connection
aborted (``limits.StreamBuffers``).

Supervisors: one reply per message received: ``auth``, ``answer`` (accepted, or
refused with a reason) or ``error``; once authenticated (and only then), also events as
they happen and the state ten times a second. Orders and character changes are executed
only once authenticated. JSON with non-finite numbers (``NaN``, ``1e400``) is an error
naming where it was.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any

from fastapi import WebSocket, WebSocketDisconnect

from sparring.server.behaviour.world import ORDERS
from sparring.server.output import strictjson
from sparring.server.output.limits import STALLED_AFTER_S, StalledError, TokenBucket
from sparring.server.output.security import bearer_ok, token_matches
from sparring.server.output.stream import ClientSlot, TooSlowError

if TYPE_CHECKING:
    from sparring.server.app import Server

logger = logging.getLogger(__name__)
MAX_NAME = 64  # as CharacterBody.name


def _bucket(server: Server) -> TokenBucket:
    rate = server.cfg.ws_rate_hz
    return TokenBucket(rate, max(1, int(2 * rate)))


def slot_summary(slots: Iterable[ClientSlot]) -> dict[str, int]:
    """What the stream holds for its clients: at most one frame each, and queued texts."""
    slots = list(slots)
    return {
        "frames_held": sum(s._frame is not None for s in slots),
        "texts_queued_max": max((len(s._texts) for s in slots), default=0),
        "frames_sent": sum(s.stats.frames_sent for s in slots),
        "frames_skipped": sum(s.stats.frames_skipped for s in slots),
    }


# -- viewers -------------------------------------------------------------------------


async def serve_stream(server: Server, ws: WebSocket) -> None:
    await ws.accept()
    slot = server.stream.add(f"viewer {ws.client}")
    sending = _Sending()
    tasks = [
        asyncio.create_task(_push_stream(server, ws, slot, sending)),
        asyncio.create_task(_ignore_viewer(server, ws)),
        asyncio.create_task(_watch_stall(sending)),
    ]
    try:
        done, _ = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        finished = [t for t in done if not t.cancelled()]
        for t in finished:
            if t.exception() is not None:
                logger.error("stream client %s failed: %r", slot.name, t.exception())
        ends = {t.result() for t in finished if t.exception() is None}
    finally:
        for t in tasks:
            t.cancel()
        server.stream.remove(slot)
    if "stalled" in ends:
        server.rejects.reject("viewer", "stalled")
        raise StalledError(f"{slot.name} took nothing for {STALLED_AFTER_S:g} s")
    if "flood" in ends:
        await _close_quietly(ws, 1008, "viewers are read-only")


class _Sending:
    """When the viewer's send in progress started (loop time), None between sends.

    One watchdog per viewer reads it, instead of a timeout around each send: in Python
    3.11 ``asyncio.wait_for`` costs a task and a timer per call, about as much CPU as the
    send itself, 60 times a second per viewer.
    """

    def __init__(self) -> None:
        self.since_s: float | None = None


async def _push_stream(server: Server, ws: WebSocket, slot: ClientSlot, sending: _Sending) -> str:
    """Send the slot's contents as they come (the stall watchdog ends a blocked send)."""
    loop = asyncio.get_running_loop()
    try:
        sending.since_s = loop.time()
        await ws.send_text(server.hello_json())
        while True:
            sending.since_s = None
            texts, frame = await slot.take()
            sending.since_s = loop.time()
            for text in texts:
                await ws.send_text(text)
            if frame is not None:
                await ws.send_bytes(frame)
    except (WebSocketDisconnect, TooSlowError, RuntimeError, OSError) as exc:
        logger.info("stream client %s left: %s", slot.name, exc)
    return "left"


async def _watch_stall(sending: _Sending) -> str:
    """ "stalled" once one send has waited ``STALLED_AFTER_S`` (looked at 4 times as often)."""
    loop = asyncio.get_running_loop()
    while True:
        await asyncio.sleep(STALLED_AFTER_S / 4)
        since = sending.since_s
        if since is not None and loop.time() - since >= STALLED_AFTER_S:
            return "stalled"


async def _ignore_viewer(server: Server, ws: WebSocket) -> str:
    """Read and drop what a viewer sends; "flood" once it sends faster than allowed."""
    bucket = _bucket(server)
    while True:
        message = await ws.receive()
        if message["type"] == "websocket.disconnect":
            return "left"
        server.rejects.reject("viewer", "ignored-message")
        if not bucket.allow():
            server.rejects.reject("viewer", "flood-closed")
            logger.debug("viewer %s closed: messages faster than %g/s", ws.client, bucket.rate_hz)
            return "flood"


async def _close_quietly(ws: WebSocket, code: int, reason: str) -> None:
    with contextlib.suppress(RuntimeError, OSError, WebSocketDisconnect):
        await ws.close(code, reason)


# -- supervisors ---------------------------------------------------------------------


class Supervisor:
    """One supervisor connection's state: authenticated or not, and its rate bucket."""

    def __init__(self, server: Server, authorization: str | None) -> None:
        self.server = server
        self.authed = bearer_ok(server.token, authorization)
        self.bucket = _bucket(server)

    def _reject(self, reason: str, text: str) -> dict[str, Any]:
        self.server.rejects.reject("supervisor", reason)
        logger.debug("supervisor reject (%s)", reason)
        return {"type": "error", "reason": text}

    async def reply(self, message: Mapping[str, Any]) -> dict[str, Any]:
        """The reply to one received ASGI message (text or bytes)."""
        text = message.get("text")
        if text is None:
            return self._reject("binary-message", "expected a JSON text message")
        if len(text) > self.server.cfg.max_body_bytes:
            return self._reject("oversize", f"message over {self.server.cfg.max_body_bytes} bytes")
        if not self.bucket.allow():
            return self._reject("rate-limited", f"more than {self.bucket.rate_hz:g} messages/s")
        try:
            msg = strictjson.loads(text)
        except strictjson.ParseError as exc:
            return self._reject("non-finite-number", str(exc))
        except (ValueError, RecursionError):
            return self._reject("bad-json", "expected a JSON object with a type")
        if not isinstance(msg, dict) or not isinstance(msg.get("type"), str):
            return self._reject("bad-json", "expected a JSON object with a type")
        return await self._typed(msg["type"], msg)

    async def _typed(self, kind: str, msg: dict[str, Any]) -> dict[str, Any]:
        if kind == "auth":
            self.authed = token_matches(self.server.token, msg.get("token"))
            if not self.authed:
                self.server.rejects.reject("supervisor", "bad-token")
            return {"type": "auth", "ok": self.authed}
        if kind not in ("order", "character", "autonomy"):
            return self._reject("unknown-type", f"unknown message type {kind[:40]!r}")
        value = msg.get({"order": "order", "character": "name", "autonomy": "on"}[kind])
        refusal = self._refusal(kind, value, msg.get("fighter"))
        if refusal is not None:
            shown = value[:MAX_NAME] if isinstance(value, str) else None
            return {"type": "answer", "request": kind, "value": shown, "accepted": False,
                    "order_id": None, "reason": refusal}  # fmt: skip
        if kind == "autonomy":
            value = "on" if value else "off"
        answer = await self.server.request(kind, str(value), msg.get("fighter"), "supervisor-ws")
        if answer.reason and answer.reason.startswith(("unknown ", "no fighter")):
            self.server.rejects.reject("supervisor", f"bad-{kind}")
        return {"type": "answer", "request": kind, "value": value, "accepted": answer.accepted,
                "order_id": answer.order_id, "reason": answer.reason}  # fmt: skip

    def _refusal(self, kind: str, value: object, fighter: object) -> str | None:
        """Why a request is refused at the edge (the world never sees it), else None."""
        if not self.authed:
            self.server.rejects.reject("supervisor", "unauthorized")
            return "supervisor token required"
        if fighter is not None and (type(fighter) is not int or not 0 <= fighter <= 65535):
            self.server.rejects.reject("supervisor", "bad-fighter")
            return "fighter must be an integer id (0..65535) or absent"
        if kind == "order" and value not in ORDERS:
            self.server.rejects.reject("supervisor", "bad-order")
            return f"unknown order; expected one of {', '.join(ORDERS)}"
        if kind == "autonomy" and not isinstance(value, bool):
            self.server.rejects.reject("supervisor", "bad-autonomy")
            return "on must be true or false"
        if kind == "character" and not (isinstance(value, str) and 0 < len(value) <= MAX_NAME):
            self.server.rejects.reject("supervisor", "bad-character")
            return f"name must be a string of 1 to {MAX_NAME} characters"
        return None


async def serve_supervisor(server: Server, ws: WebSocket) -> None:
    await ws.accept()
    session = Supervisor(server, ws.headers.get("authorization"))
    feed = _Feed(server, ws)
    try:
        feed.follow(session.authed)
        while True:
            message = await ws.receive()
            if message["type"] == "websocket.disconnect":
                break
            await ws.send_text(json.dumps(await session.reply(message)))
            feed.follow(session.authed)
    except (WebSocketDisconnect, TooSlowError, RuntimeError, OSError) as exc:
        logger.info("supervisor %s left: %s", ws.client, exc)
    finally:
        feed.follow(False)


class _Feed:
    """What a supervisor is sent unasked, events and state, only while it is authenticated:
    without the token a connection gets one reply per message and nothing else."""

    def __init__(self, server: Server, ws: WebSocket) -> None:
        self.server, self.ws = server, ws
        self.slot: ClientSlot | None = None
        self.task: asyncio.Task[None] | None = None

    def follow(self, authed: bool) -> None:
        """Start pushing once authenticated; stop if the token is taken back."""
        if authed and self.task is None:
            self.slot = self.server.supervisors.add(f"supervisor {self.ws.client}")
            self.task = asyncio.create_task(_push_supervisor(self.server, self.ws, self.slot))
        elif not authed and self.task is not None:
            self.task.cancel()
            self.task = None
            if self.slot is not None:
                self.server.supervisors.remove(self.slot)
                self.slot = None


async def _push_supervisor(server: Server, ws: WebSocket, slot: ClientSlot) -> None:
    """Events as they happen, and the state ten times a second."""
    try:
        while True:
            for text in await _take_or_timeout(slot, 0.1):
                await ws.send_text(text)
            await ws.send_text(
                json.dumps({"type": "state", **server.world.snapshot(server.now_s())})
            )
    except (WebSocketDisconnect, RuntimeError, TooSlowError, OSError) as exc:
        logger.info("supervisor push to %s ended: %s", slot.name, exc)


async def _take_or_timeout(slot: ClientSlot, timeout_s: float) -> list[str]:
    try:
        texts, _ = await asyncio.wait_for(slot.take(), timeout=timeout_s)
    except TimeoutError:
        return []
    return texts
