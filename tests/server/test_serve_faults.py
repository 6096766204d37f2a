"""Faults at run time, injected into a real server on loopback (the ``Server`` class in
this process): a planner that raises, a planning process that dies, a tick that raises.

Each must cost one refused order or one counted, rate-limited log line, never a
fighter stuck in "a strike is being prepared" or a frozen stream.
"""

from __future__ import annotations

import asyncio
import logging
import multiprocessing
import os
import signal
import time
from typing import Any

import httpx
import pytest
import websockets

from sparring.bench import live
from sparring.protocol import frame as wire
from sparring.protocol import messages
from sparring.server.failures import FailureLog
from tests.server.test_serve_live import AUTH, HEAD, _hold_head_until_in_range, _keep_head


class VanishedClips:
    """A planner whose clips cannot be read any more: every strike fails, as one did when
    a database's BVH folder went away under a running server."""

    def warm_up(self, *_args: object) -> None:
        pass

    def plan(self, *_args: object) -> None:
        raise FileNotFoundError("clip Male2_E1_JabLeft.bvh is gone")


async def _next_event(ws: Any, kind: str, timeout_s: float = 10.0) -> messages.Event:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        data = await asyncio.wait_for(ws.recv(), timeout=end - time.monotonic())
        if isinstance(data, str):
            msg = messages.parse_message(data)
            if isinstance(msg, messages.Event) and msg.kind == kind:
                return msg
    raise AssertionError(f"no {kind} event")


def test_a_planner_that_raises_refuses_the_order_and_the_fighter_stays_in_guard(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(live, "planner", VanishedClips)

    async def scenario(server: live.Live) -> None:
        base = f"http://127.0.0.1:{server.http_port}"
        await _hold_head_until_in_range(server, HEAD)
        keep = asyncio.create_task(_keep_head(server, HEAD, 4.0))
        stream = f"ws://127.0.0.1:{server.http_port}/ws/stream"
        async with (
            websockets.connect(stream) as ws,
            httpx.AsyncClient(base_url=base, headers=AUTH) as http,
        ):
            for order in ("punch-left", "kick-right"):  # the second is not "being prepared"
                first = await http.post("/api/orders", json={"order": order})
                assert first.status_code == 202, first.text
                refused = await _next_event(ws, "order_refused")
                assert refused.order == order
                assert refused.extra["order_id"] == first.json()["order_id"]
                assert refused.reason is not None and "planning failed" in refused.reason
                assert "Male2_E1_JabLeft.bvh is gone" in refused.reason
                fighter = (await http.get("/api/state")).json()["fighters"][0]
                assert not fighter["preparing"] and fighter["state"] == "guard", fighter
            health = (await http.get("/api/health")).json()
        await keep
        assert health["plans_failed"] == 2 and health["tick_errors"] == 0

    with live.running() as server:
        asyncio.run(scenario(server))


def test_a_planning_process_that_dies_refuses_orders_with_the_reason(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(live, "planner", lambda: None)  # plan in a process of its own

    async def scenario(server: live.Live) -> None:
        base = f"http://127.0.0.1:{server.http_port}"
        async with httpx.AsyncClient(base_url=base, headers=AUTH) as http:
            while not (await http.get("/api/health")).json()["planner_ready"]:
                await asyncio.sleep(0.1)
            await _hold_head_until_in_range(server, HEAD)
            keep = asyncio.create_task(_keep_head(server, HEAD, 6.0))
            for child in multiprocessing.active_children():
                os.kill(child.pid or 0, signal.SIGKILL)
                child.join(5)
            answer = await _order_until_refused(http)
            fighter = (await http.get("/api/state")).json()["fighters"][0]
            await keep
        assert answer.status_code == 409
        assert answer.json()["reason"].startswith("planning failed: BrokenProcessPool")
        assert not fighter["preparing"] and fighter["state"] == "guard", fighter

    with live.running(planning="process") as server:
        asyncio.run(scenario(server))


async def _order_until_refused(http: httpx.AsyncClient) -> httpx.Response:
    """Orders until one is refused at once (the pool may notice the death a moment late)."""
    for _ in range(50):
        answer = await http.post("/api/orders", json={"order": "punch-right"})
        if answer.status_code != 202:
            return answer
        await asyncio.sleep(0.2)  # accepted before the death was noticed: refused by event
    raise AssertionError("orders were still accepted by a dead planning process")


def _boom(*_args: object, **_kwargs: object) -> list[str]:
    raise ValueError("corrupt clip state")


def test_a_tick_that_raises_is_counted_logged_rate_limited_and_the_stream_goes_on(
    caplog: pytest.LogCaptureFixture,
) -> None:
    async def frames(port: int, seconds: float) -> list[wire.Frame]:
        got = []
        async with websockets.connect(f"ws://127.0.0.1:{port}/ws/stream") as ws:
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                data = await asyncio.wait_for(ws.recv(), timeout=2)
                if isinstance(data, bytes):
                    got.append(wire.decode_frame(data))
        return got

    with caplog.at_level(logging.ERROR, logger="sparring.server.app"), live.running() as server:
        fighter = server.server.world.fighters[0]
        failures = FailureLog(logging.getLogger("sparring.server.app"), "tick", period_s=0.5)
        server.call(setattr, server.server, "tick_failures", failures)
        server.call(setattr, fighter, "update", _boom)  # every tick from now on raises
        got = asyncio.run(frames(server.http_port, 2.0))
        health = httpx.get(f"http://127.0.0.1:{server.http_port}/api/health").json()
    ids = [f.frame_id for f in got]
    assert len(ids) > 60 and ids == sorted(set(ids)), "the stream stopped or repeated frames"
    assert health["tick_errors"] >= 60 and health["status"] == "ok"
    lines = [r for r in caplog.records if "tick failed in fighter 0" in r.getMessage()]
    assert lines[0].exc_info is not None and "ValueError at" in lines[0].getMessage()
    assert all(r.exc_info is None for r in lines[1:])  # one traceback, then summaries
    assert 2 <= len(lines) <= 8, [r.getMessage() for r in lines]  # 2 s at one per 0.5 s
    assert "more times" in lines[-1].getMessage()


def test_a_tick_that_fails_whole_is_counted_and_the_frame_id_still_advances() -> None:
    with live.running() as server:
        world = server.server.world
        server.call(setattr, world, "_frame", _boom)
        before = server.call(lambda: world.frame_id)
        time.sleep(0.5)
        after = server.call(lambda: world.frame_id)
        errors = server.call(lambda: server.server.tick_failures.counts())
        server.call(delattr, world, "_frame")  # the fault goes: frames flow again
        health = httpx.get(f"http://127.0.0.1:{server.http_port}/api/health").json()
    assert after - before >= 15
    (kind, count), *_ = errors.items()
    assert kind.startswith("tick: ValueError at ") and count >= 15
    assert health["tick_errors"] >= count
