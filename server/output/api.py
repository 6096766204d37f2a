"""The web face of the server: HTTP API, WebSockets and the static clients (FastAPI).

Handlers parse and hand requests to the tick (``Server.request``); they never touch
the world themselves. Supervisor actions need the token (``Authorization: Bearer``;
on the supervisor WebSocket, the header or a first ``{"type": "auth"}`` message).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import secrets
from collections.abc import AsyncIterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from fastapi import Depends, FastAPI, Header, HTTPException, Query, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, Field

import clients
from server.behaviour.world import ORDERS
from server.output.stream import TooSlowError

if TYPE_CHECKING:
    from server.app import Server

logger = logging.getLogger(__name__)
WEB = Path(clients.__file__).resolve().parent / "web"


class OrderBody(BaseModel):
    order: Literal["kick-left", "kick-right", "punch-left", "punch-right"]
    fighter: int | None = Field(default=None, ge=0, le=65535)


class CharacterBody(BaseModel):
    name: str = Field(min_length=1, max_length=64)
    fighter: int | None = Field(default=None, ge=0, le=65535)


def _answer_json(answer: Any) -> JSONResponse:
    body = {"accepted": answer.accepted, "order_id": answer.order_id, "reason": answer.reason}
    return JSONResponse(body, status_code=202 if answer.accepted else 409)


def create_app(server: Server) -> FastAPI:
    @contextlib.asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        await server.start()
        try:
            yield
        finally:
            await server.stop()

    app = FastAPI(title="Sparring", version="0.1.0", lifespan=lifespan)

    def supervisor(authorization: str | None = Header(default=None)) -> None:
        if not _token_ok(server, authorization):
            raise HTTPException(401, "supervisor token required: Authorization: Bearer TOKEN")

    @app.post("/api/orders", status_code=202, dependencies=[Depends(supervisor)])
    async def post_order(body: OrderBody) -> JSONResponse:
        return _answer_json(await server.request("order", body.order, body.fighter, "http"))

    @app.post("/api/character", status_code=202, dependencies=[Depends(supervisor)])
    async def post_character(body: CharacterBody) -> JSONResponse:
        return _answer_json(await server.request("character", body.name, body.fighter, "http"))

    @app.get("/api/state")
    async def get_state() -> dict[str, Any]:
        return server.world.snapshot(server.now_s())

    @app.get("/api/health")
    async def get_health(window_s: float = Query(default=60.0, gt=0.0, le=60.0)) -> dict[str, Any]:
        """Status, rejected input per source, and tick lateness over the last ``window_s``."""
        return _health(server, window_s)

    @app.get("/api/characters")
    async def get_characters() -> list[dict[str, Any]]:
        return [c.summary() for c in server.world.characters.values()]

    @app.get("/api/walls")
    async def get_walls() -> list[dict[str, Any]]:
        return [
            {
                "name": w.name,
                "lower_left_m": w.lower_left_m,
                "lower_right_m": w.lower_right_m,
                "upper_left_m": w.upper_left_m,
            }
            for w in server.cfg.walls
        ]

    @app.websocket("/ws/stream")
    async def ws_stream(ws: WebSocket) -> None:
        await _serve_stream(server, ws)

    @app.websocket("/ws/supervisor")
    async def ws_supervisor(ws: WebSocket) -> None:
        await _serve_supervisor(server, ws)

    _mount_clients(app)
    return app


def _token_ok(server: Server, authorization: str | None) -> bool:
    if not authorization or not authorization.startswith("Bearer "):
        return False
    return secrets.compare_digest(authorization[len("Bearer ") :].encode(), server.token.encode())


def _health(server: Server, window_s: float) -> dict[str, Any]:
    n = max(1, int(window_s * server.cfg.rate_hz))
    late = np.array(server.lateness_s)[-n:] * 1e3
    return {
        "status": "ok",
        "ticks": server.ticks,
        "rate_hz": server.cfg.rate_hz,
        "tick_late_p50_ms": float(np.median(late)) if late.size else None,
        "tick_late_p99_ms": float(np.percentile(late, 99)) if late.size else None,
        "stream_clients": len(server.stream.clients),
        "supervisors": len(server.supervisors.clients),
        "rejected": server.rejects.snapshot(),
        "rejected_total": server.rejects.total(),
    }


def _mount_clients(app: FastAPI) -> None:
    @app.get("/", include_in_schema=False)
    async def viewer() -> FileResponse:
        return FileResponse(WEB / "index.html")

    @app.get("/supervisor", include_in_schema=False)
    async def panel() -> FileResponse:
        return FileResponse(WEB / "supervisor.html")

    app.mount("/static", StaticFiles(directory=WEB / "src", check_dir=False), name="static")
    app.mount(
        "/vendor/three",
        StaticFiles(directory=WEB / "node_modules" / "three", check_dir=False),
        name="three",
    )


async def _serve_stream(server: Server, ws: WebSocket) -> None:
    await ws.accept()
    slot = server.stream.add(f"viewer {ws.client}")
    try:
        await ws.send_text(server.hello_json())
        while True:
            texts, frame = await slot.take()
            for text in texts:
                await ws.send_text(text)
            if frame is not None:
                await ws.send_bytes(frame)
    except (WebSocketDisconnect, TooSlowError) as exc:
        logger.info("stream client %s left: %s", slot.name, exc)
    except Exception:
        logger.exception("stream client %s failed; closing it", slot.name)
    finally:
        server.stream.remove(slot)


async def _serve_supervisor(server: Server, ws: WebSocket) -> None:
    await ws.accept()
    authed = _token_ok(server, ws.headers.get("authorization"))
    slot = server.supervisors.add(f"supervisor {ws.client}")
    pusher = asyncio.create_task(_push_supervisor(server, ws, slot))
    try:
        while True:
            authed = await _supervisor_message(server, ws, await ws.receive_text(), authed)
    except (WebSocketDisconnect, TooSlowError):
        pass
    except Exception:
        logger.exception("supervisor %s failed; closing it", slot.name)
    finally:
        pusher.cancel()
        server.supervisors.remove(slot)


async def _push_supervisor(server: Server, ws: WebSocket, slot: Any) -> None:
    """Events as they happen, and the state ten times a second."""
    try:
        while True:
            for text in await _take_or_timeout(slot, 0.1):
                await ws.send_text(text)
            await ws.send_text(
                json.dumps({"type": "state", **server.world.snapshot(server.now_s())})
            )
    except (WebSocketDisconnect, RuntimeError, TooSlowError) as exc:
        logger.info("supervisor push to %s ended: %s", slot.name, exc)


async def _take_or_timeout(slot: Any, timeout_s: float) -> list[str]:
    try:
        texts, _ = await asyncio.wait_for(slot.take(), timeout=timeout_s)
    except TimeoutError:
        return []
    return texts


async def _supervisor_message(server: Server, ws: WebSocket, text: str, authed: bool) -> bool:
    try:
        msg = json.loads(text)
        kind = msg["type"]
    except (ValueError, KeyError, TypeError):
        server.rejects.reject("supervisor", "bad-json")
        await ws.send_text(
            json.dumps({"type": "error", "reason": "expected a JSON object with a type"})
        )
        return authed
    if kind == "auth":
        authed = secrets.compare_digest(str(msg.get("token", "")).encode(), server.token.encode())
        await ws.send_text(json.dumps({"type": "auth", "ok": authed}))
        return authed
    if kind not in ("order", "character"):
        server.rejects.reject("supervisor", "unknown-type")
        await ws.send_text(
            json.dumps({"type": "error", "reason": f"unknown message type {kind!r}"})
        )
        return authed
    if not authed:
        await ws.send_text(
            json.dumps(
                {
                    "type": "answer",
                    "request": kind,
                    "accepted": False,
                    "reason": "supervisor token required",
                }
            )
        )
        return authed
    value = msg.get("order") if kind == "order" else msg.get("name")
    if not isinstance(value, str) or (kind == "order" and value not in ORDERS):
        server.rejects.reject("supervisor", f"bad-{kind}")
    fighter = msg.get("fighter") if isinstance(msg.get("fighter"), int) else None
    answer = await server.request(kind, str(value), fighter, "supervisor-ws")
    await ws.send_text(
        json.dumps(
            {
                "type": "answer",
                "request": kind,
                "value": value,
                "accepted": answer.accepted,
                "order_id": answer.order_id,
                "reason": answer.reason,
            }
        )
    )
    return authed
