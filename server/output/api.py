"""The web face of the server: HTTP API, WebSockets and the static clients (FastAPI).

Handlers parse and hand requests to the tick (``Server.request``); they never touch
the world themselves. Supervisor actions need the token (``Authorization: Bearer``;
on the supervisor WebSocket, the header or a first ``{"type": "auth"}`` message).
Bad input is answered with a reason and counted in ``server.rejects`` per source
("http", "supervisor", "viewer", "xr": the headset tracker's ``/ws/tracker``), shown at
``GET /api/health``; see ``security`` and ``limits`` for the origin rule, body size limit
and WebSocket rate limit, ``tracker`` for the headset tracker's rules.
"""

from __future__ import annotations

import contextlib
import logging
import time
from collections.abc import AsyncIterator
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import anyio.to_thread
import numpy as np
from fastapi import Depends, FastAPI, Header, HTTPException, Query, Request, WebSocket
from fastapi import Path as PathParam
from fastapi.exception_handlers import (
    http_exception_handler,
    request_validation_exception_handler,
)
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field
from starlette.exceptions import HTTPException as StarletteHTTPException

from sparring import clients
from sparring.server import health
from sparring.server.output import sockets, tracker
from sparring.server.output.bodies import LODS
from sparring.server.output.connections import ConnectionGuard
from sparring.server.output.hosts import WILDCARDS, AllowedHosts, allowed_hosts
from sparring.server.output.limits import BodyLimit, StreamBuffers, TooLargeError
from sparring.server.output.security import SameOrigin, bearer_ok, recorder
from sparring.server.output.strictjson import StrictJsonRoute

if TYPE_CHECKING:
    from sparring.server.app import Server

logger = logging.getLogger(__name__)
WEB = Path(clients.__file__).resolve().parent / "web"
_REASONS = {400: "bad-request", 401: "unauthorized", 404: "not-found", 405: "method-not-allowed"}


class _Strict(BaseModel):
    # A request body is read as written: no "TRUE" for true, no "3" for 3 (pydantic's lax
    # mode would coerce them, and the OpenAPI schema promises the JSON types).
    model_config = ConfigDict(strict=True)


def _json_number(value: object) -> object:
    if isinstance(value, bool) or not isinstance(value, int | float | None):
        raise ValueError("must be a JSON number")
    return value


# JSON Schema's integer includes 3.0; strict pydantic would refuse it, lax would take "3".
FighterIndex = Annotated[
    int | None, Field(default=None, ge=0, le=65535, strict=False), BeforeValidator(_json_number)
]


class OrderBody(_Strict):
    order: Literal["kick-left", "kick-right", "punch-left", "punch-right"]
    fighter: FighterIndex = None


class AutonomyBody(_Strict):
    on: bool  # the fighter picks when and how to strike on its own; false: paused


class CharacterBody(_Strict):
    name: str = Field(min_length=1, max_length=64)
    fighter: FighterIndex = None


class AnswerBody(BaseModel):
    accepted: bool
    order_id: int | None = None
    reason: str | None = None


class Detail(BaseModel):
    detail: str


_SUPERVISED: dict[int | str, dict[str, Any]] = {
    202: {"model": AnswerBody, "description": "accepted"},
    400: {"model": Detail, "description": "a body that is not UTF-8 JSON"},
    401: {"model": Detail, "description": "no or wrong supervisor token"},
    409: {"model": AnswerBody, "description": "refused, with the reason"},
    413: {"model": Detail, "description": "body larger than max_body_bytes"},
}


def _answer_json(answer: Any) -> JSONResponse:
    body = {"accepted": answer.accepted, "order_id": answer.order_id, "reason": answer.reason}
    return JSONResponse(body, status_code=202 if answer.accepted else 409)


def create_app(server: Server, connections: ConnectionGuard | None = None) -> FastAPI:
    """The app; ``connections``: the guard whose limits and counts ``/api/health`` shows."""
    bodies = server.bodies

    @contextlib.asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        await server.start()
        bodies.warm(server.world.characters.values())  # after the planner's warm-up
        # The route thread pool's first use imports anyio's backend and starts a thread
        # (15-22 ms in one loop turn): done here, not under the first viewer's body request.
        await anyio.to_thread.run_sync(lambda: None)
        try:
            yield
        finally:
            await server.stop()

    app = FastAPI(title="Sparring", version="0.1.0", lifespan=lifespan)
    app.router.route_class = StrictJsonRoute  # NaN, Infinity, 1e400 in a body: 422
    record = recorder(server.rejects)
    cfg = server.cfg
    app.add_middleware(BodyLimit, max_bytes=cfg.max_body_bytes, on_reject=record)
    app.add_middleware(SameOrigin, on_reject=record)
    app.add_middleware(  # refused before anything else: DNS rebinding
        AllowedHosts, hosts=allowed_hosts(cfg), on_reject=record, any_ip=cfg.host in WILDCARDS
    )
    app.add_middleware(StreamBuffers)  # outermost: it needs uvicorn's own send
    _count_errors(app, record)

    async def supervisor(authorization: str | None = Header(default=None)) -> None:
        # async: a plain def dependency would be run in a thread, one hop per order
        if not bearer_ok(server.token, authorization):
            raise HTTPException(401, "supervisor token required: Authorization: Bearer TOKEN")

    @app.post(
        "/api/orders", status_code=202, dependencies=[Depends(supervisor)], responses=_SUPERVISED
    )
    async def post_order(body: OrderBody) -> JSONResponse:
        answer = await server.request("order", body.order, body.fighter, "http")
        _count_refusal(server, "http", answer)
        return _answer_json(answer)

    @app.post(
        "/api/character",
        status_code=202,
        dependencies=[Depends(supervisor)],
        responses=_SUPERVISED,
    )
    async def post_character(body: CharacterBody) -> JSONResponse:
        answer = await server.request("character", body.name, body.fighter, "http")
        _count_refusal(server, "http", answer)
        return _answer_json(answer)

    @app.post(
        "/api/autonomy", status_code=202, dependencies=[Depends(supervisor)], responses=_SUPERVISED
    )
    async def post_autonomy(body: AutonomyBody) -> JSONResponse:
        answer = await server.request("autonomy", "on" if body.on else "off", None, "http")
        return _answer_json(answer)

    @app.get("/api/state")
    async def get_state() -> dict[str, Any]:
        return server.world.snapshot(server.now_s())

    @app.get("/api/health")
    async def get_health(window_s: float = Query(default=60.0, gt=0.0, le=60.0)) -> dict[str, Any]:
        """Status (ok, or degraded with the reasons), each input source, rejected input per
        source, tick lateness, garbage collections over the last ``window_s``, connections."""
        return {**_health(server, window_s), "connections": connections and connections.summary()}

    @app.get("/api/characters")
    async def get_characters() -> list[dict[str, Any]]:
        return [c.summary() for c in server.world.characters.values()]

    @app.get(
        "/api/characters/{name}/body.glb",
        response_class=Response,
        responses={200: {"content": {"model/gltf-binary": {}}}, 404: {"model": Detail}},
    )
    def get_body(
        name: str = PathParam(max_length=64), lod: int = Query(default=0, ge=0, le=LODS[-1])
    ) -> Response:
        """The character's skinned body, binary glTF 2.0 (a thread: it may wait for its build);
        ``lod`` 1: about 7 000 vertices instead of 15 000, for renderers without a GPU."""
        character = server.world.characters.get(name)
        if character is None:
            raise HTTPException(404, f"unknown character {name!r}")
        return Response(bodies.glb(character, lod), media_type="model/gltf-binary")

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
        await sockets.serve_stream(server, ws)

    @app.websocket("/ws/supervisor")
    async def ws_supervisor(ws: WebSocket) -> None:
        await sockets.serve_supervisor(server, ws)

    @app.websocket("/ws/tracker")
    async def ws_tracker(ws: WebSocket) -> None:
        await tracker.serve_tracker(server, ws)

    _mount_clients(app)
    return app


def _count_errors(app: FastAPI, record: Any) -> None:
    """Every 4xx the framework produces is counted under "http" (413s where they happen)."""

    async def invalid(request: Request, exc: Exception) -> Response:
        assert isinstance(exc, RequestValidationError)
        where = {str(e.get("loc", ("body",))[0]) for e in exc.errors()}
        kind = "json" if any(e.get("type") == "json_invalid" for e in exc.errors()) else "input"
        record("http", f"invalid-{kind}", f"{request.url.path} {sorted(where)}")
        return await request_validation_exception_handler(request, exc)

    async def http_error(request: Request, exc: Exception) -> Response:
        assert isinstance(exc, StarletteHTTPException)
        if not isinstance(exc, TooLargeError):
            reason = _REASONS.get(exc.status_code, f"status-{exc.status_code}")
            record("http", reason, f"{request.method} {request.url.path[:120]}")
        return await http_exception_handler(request, exc)

    app.add_exception_handler(RequestValidationError, invalid)
    app.add_exception_handler(StarletteHTTPException, http_error)


def _count_refusal(server: Server, source: str, answer: Any) -> None:
    """Refusals that name bad input (not a busy fighter) count as rejects."""
    reason = answer.reason or ""
    for prefix, label in (("unknown ", "unknown-"), ("no fighter", "unknown-fighter")):
        if reason.startswith(prefix):
            tail = reason.split()[1] if label == "unknown-" else ""
            server.rejects.reject(source, label + tail)


def _costs(name: str, seconds: np.ndarray) -> dict[str, float | None]:
    """p50, p99 and max of some durations, in ms (None if there were none)."""
    ms = seconds * 1e3
    if not ms.size:
        return {f"{name}_{k}_ms": None for k in ("p50", "p99", "max")}
    p50, p99 = np.percentile(ms, [50, 99])
    return {
        f"{name}_p50_ms": float(p50),
        f"{name}_p99_ms": float(p99),
        f"{name}_max_ms": float(ms.max()),
    }


def _late_ticks(server: Server, window_s: float) -> list[list[float]]:
    """[deadline on the machine's monotonic clock (s), lateness (ms)] of the ticks over
    ``LATE_TICK_S`` in the window: a benchmark lines them up with another process's stalls."""
    since = time.monotonic() - window_s
    return [[t, late * 1e3] for t, late in server.late_ticks if t >= since]


def _health(server: Server, window_s: float) -> dict[str, Any]:
    n = max(1, int(window_s * server.cfg.rate_hz))
    slots = list(server.stream.clients)
    return {
        **health.summary(server.inputs()),  # status, degraded, head_sample_age_s, inputs
        "planner_ready": server.planner_ready,
        "bodies_ready": server.bodies.ready(),
        "ticks": server.ticks,
        "tick_errors": server.tick_failures.total,
        "plans_failed": server.world.plans_failed,
        "strikes_refused": server.world.strikes_refused,  # no clip met the quality targets
        "rate_hz": server.cfg.rate_hz,
        **_costs("tick_late", np.array(server.lateness_s)[-n:]),  # how late each tick started
        **_costs("tick_cost", np.array(server.tick_cost_s)[-n:]),
        "late_ticks": _late_ticks(server, window_s),
        "extra_ticks": len(server.extra_cost_s),  # the last 600 at most
        **_costs("extra_tick_cost", np.array(server.extra_cost_s)),
        "stream_clients": len(slots),
        "supervisors": len(server.supervisors.clients),
        "stream_slots": sockets.slot_summary(slots),
        "gc": server.gc_watch.snapshot(window_s),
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

    # StaticFiles resolves each path and refuses any outside its folder (404), symlinks
    # included (follow_symlink=False); tests/security/test_static_traversal.py checks it.
    app.mount("/static", StaticFiles(directory=WEB / "src", check_dir=False), name="static")
    app.mount(
        "/vendor/three",
        StaticFiles(directory=WEB / "node_modules" / "three", check_dir=False),
        name="three",
    )
