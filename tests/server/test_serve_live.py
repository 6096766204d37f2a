"""The real server on loopback: head frames in (OSC, oscsend, DTrack), the stream out, orders."""

from __future__ import annotations

import asyncio
import json
import shutil
import socket
import subprocess
import time
from typing import Any

import httpx
import numpy as np
import websockets
from pythonosc.udp_client import SimpleUDPClient

from sparring.bench.live import Live, running
from sparring.clients.tracker_replay.sender import dtrack_pose_datagram
from sparring.protocol import frame as wire
from sparring.protocol import messages

AUTH = {"Authorization": "Bearer test-token"}
HEAD = (0.0, 1.6, 1.2)


async def _collect(
    port: int, seconds: float, during: Any = None
) -> tuple[list[Any], list[wire.Frame]]:
    """Messages (JSON) and frames received on /ws/stream for ``seconds``."""
    texts: list[Any] = []
    frames: list[wire.Frame] = []
    async with websockets.connect(f"ws://127.0.0.1:{port}/ws/stream") as ws:
        end = time.monotonic() + seconds
        task = asyncio.create_task(during()) if during else None
        while time.monotonic() < end:
            try:
                data = await asyncio.wait_for(ws.recv(), timeout=0.5)
            except TimeoutError:
                continue
            if isinstance(data, bytes):
                frames.append(wire.decode_frame(data))
            else:
                texts.append(messages.parse_message(data))
        if task:
            await task
    return texts, frames


def _send_osc_head(live: Live, pos: tuple[float, float, float], n: int = 30) -> None:
    client = SimpleUDPClient("127.0.0.1", live.osc_port)
    for _ in range(n):
        client.send_message("/tracker/head/pose", [*pos, 0.0, 0.0, 0.0, 1.0])
        time.sleep(0.005)


async def _hold_head_until_in_range(live: Live, pos: tuple[float, float, float]) -> None:
    """Keep the head still and tracked until the fighter has walked into range, in guard,
    and the server says its planner is warm and its bodies built (a fighter walks in, 1.2 m
    in three steps, in about 1.5 s: sooner than the start's warm-up plans and body builds
    finish beside the tests; an order overtakes queued builds, but waits for the one
    running, 0.1-0.3 s)."""
    osc = SimpleUDPClient("127.0.0.1", live.osc_port)
    base = f"http://127.0.0.1:{live.http_port}"
    async with httpx.AsyncClient() as http:
        for _ in range(400):
            osc.send_message("/tracker/head/pose", [*pos, 0.0, 0.0, 0.0, 1.0])
            f = (await http.get(f"{base}/api/state")).json()["fighters"][0]
            health = (await http.get(f"{base}/api/health")).json()
            ready = health["planner_ready"] and health["bodies_ready"]
            if (
                ready
                and f["state"] == "guard"
                and f["distance_m"] is not None
                and f["distance_m"] < 1.0
            ):
                return
            await asyncio.sleep(0.02)
    raise AssertionError("the fighter never came into range")


async def _keep_head(live: Live, pos: tuple[float, float, float], seconds: float) -> None:
    osc = SimpleUDPClient("127.0.0.1", live.osc_port)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        osc.send_message("/tracker/head/pose", [*pos, 0.0, 0.0, 0.0, 1.0])
        await asyncio.sleep(0.02)


def test_hello_then_frames_that_follow_the_head() -> None:
    with running() as live:

        async def move_head() -> None:
            await asyncio.sleep(0.3)
            await asyncio.to_thread(_send_osc_head, live, (0.3, 1.6, 0.0))

        texts, frames = asyncio.run(_collect(live.http_port, 1.5, move_head))
    hello = texts[0]
    assert isinstance(hello, messages.Hello) and hello.protocol == 1 and hello.rate_hz == 60.0
    skel = hello.fighters[0].skeleton
    assert "LeftFist" in skel.joint_names and skel.offsets_m.shape == (len(skel.joint_names), 3)
    assert len(frames) > 40  # about 60 a second
    ids = [f.frame_id for f in frames]
    assert ids == sorted(ids)
    assert frames[0].tracking == wire.TrackingStatus.LOST
    tracked = [f for f in frames if f.tracking == wire.TrackingStatus.OK]
    assert tracked and tracked[0].head_valid
    np.testing.assert_allclose(tracked[-1].head_position_m, [0.3, 1.6, 0.0], atol=1e-6)
    assert tracked[-1].fighters[0].joint_count == len(skel.joint_names)
    # The head went quiet after its last sample: half a second later it is reported lost.
    assert frames[-1].tracking == wire.TrackingStatus.LOST and frames[-1].head_valid
    events = [t.kind for t in texts if isinstance(t, messages.Event)]
    assert events.index("tracking_ok") < events.index("tracking_lost")


def test_oscsend_and_dtrack_datagrams_move_the_head() -> None:
    oscsend = shutil.which("oscsend")
    assert oscsend, "liblo-tools (oscsend) is needed: .ci/run installs it"
    with running() as live:
        for _ in range(5):
            subprocess.run(
                [
                    oscsend,
                    "127.0.0.1",
                    str(live.osc_port),
                    "/tracker/head/pose",
                    "fffffff",
                    "-0.4",
                    "1.5",
                    "0.2",
                    "0",
                    "0",
                    "0",
                    "1",
                ],
                check=True,
            )
        time.sleep(0.1)
        state = httpx.get(f"http://127.0.0.1:{live.http_port}/api/state").json()
        np.testing.assert_allclose(state["head_m"], [-0.4, 1.5, 0.2], atol=1e-6)
        assert state["tracking"] == "ok"
        time.sleep(live.server.cfg.tracking.lost_after_s + 0.2)  # let OSC go quiet first
        encode = dtrack_pose_datagram(0)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for k in range(10):
                s.sendto(
                    encode(k, k / 60, np.array([0.5, 1.7, -0.3]), np.array([0, 0, 0, 1.0])),
                    ("127.0.0.1", live.dtrack_port),
                )
                time.sleep(0.005)
        time.sleep(0.1)
        state = httpx.get(f"http://127.0.0.1:{live.http_port}/api/state").json()
        np.testing.assert_allclose(state["head_m"], [0.5, 1.7, -0.3], atol=1e-6)


def test_an_order_strikes_and_a_second_one_is_refused_mid_strike() -> None:
    health: dict[str, Any] = {}
    with running() as live:
        base = f"http://127.0.0.1:{live.http_port}"

        async def orders() -> None:
            await _hold_head_until_in_range(live, HEAD)
            keep = asyncio.create_task(_keep_head(live, HEAD, 3.0))
            async with httpx.AsyncClient() as http:
                assert (
                    await http.post(f"{base}/api/orders", json={"order": "punch-left"})
                ).status_code == 401
                first = await http.post(
                    f"{base}/api/orders", json={"order": "punch-left"}, headers=AUTH
                )
                assert first.status_code == 202 and first.json()["accepted"]
                await asyncio.sleep(0.2)
                second = await http.post(
                    f"{base}/api/orders", json={"order": "kick-right"}, headers=AUTH
                )
                assert second.status_code == 409
                assert "strike" in second.json()["reason"]
                bad = await http.post(
                    f"{base}/api/orders", json={"order": "headbutt"}, headers=AUTH
                )
                assert bad.status_code == 422
            await keep
            async with httpx.AsyncClient() as http:
                health.update((await http.get(f"{base}/api/health")).json())

        texts, frames = asyncio.run(_collect(live.http_port, 10.0, orders))
    events = [t for t in texts if isinstance(t, messages.Event)]
    kinds = [e.kind for e in events]
    assert "strike_started" in kinds and "contact" in kinds and "order_refused" in kinds
    started = next(e for e in events if e.kind == "strike_started")
    contact = next(e for e in events if e.kind == "contact")
    assert started.order == contact.order == "punch-left"
    assert started.extra["order_id"] == contact.extra["order_id"]
    assert started.extra["clip"].startswith("punch-") and started.extra["clip"].endswith("-left")
    assert contact.error_m is not None and np.isfinite(contact.error_m)
    # The head held still in range: the fist lands on it, within a centimetre.
    assert started.extra["reachable"] and contact.error_m < 0.01, contact
    assert contact.extra["hit"] is True
    assert started.extra["latency_ms"] < 100.0
    # the plan's end and the contact each ticked between deadlines, and were timed
    assert health["extra_ticks"] >= 2 and health["extra_tick_cost_max_ms"] > 0.0
    states = {f.fighters[0].state for f in frames}
    assert wire.FighterState.STRIKING in states


def test_character_switch_mid_strike_keeps_the_stream_continuous() -> None:
    with running() as live:
        base = f"http://127.0.0.1:{live.http_port}"

        async def strike_then_switch() -> None:
            await _hold_head_until_in_range(live, HEAD)
            async with httpx.AsyncClient() as http:
                await http.post(f"{base}/api/orders", json={"order": "kick-right"}, headers=AUTH)
                await asyncio.sleep(0.3)
                r = await http.post(f"{base}/api/character", json={"name": "kid"}, headers=AUTH)
                assert r.status_code == 202

        texts, frames = asyncio.run(_collect(live.http_port, 9.0, strike_then_switch))
    changes = [t for t in texts if isinstance(t, messages.SkeletonChange)]
    assert changes and changes[0].fighter.character == "kid" and changes[0].fighter.generation == 1
    gens = [f.fighters[0].generation for f in frames]
    assert gens[0] == 0 and gens[-1] == 1 and gens == sorted(gens)
    # From the strike on (the fighter is placed 2 m from the user once, when first tracked).
    first = next(
        i for i, f in enumerate(frames) if f.fighters[0].state == wire.FighterState.STRIKING
    )
    frames = frames[first:]
    assert {f.fighters[0].generation for f in frames} == {0, 1}  # the switch came mid-strike
    ids = np.array([f.frame_id for f in frames])
    assert np.all(np.diff(ids) >= 1)
    roots = np.array([f.fighters[0].root_position_m for f in frames])
    steps = np.linalg.norm(np.diff(roots, axis=0), axis=1) / np.maximum(np.diff(ids), 1)
    assert steps.max() < 0.05, f"root jumped {steps.max():.3f} m in one tick"  # 3 m/s at 60 Hz


def test_state_and_health() -> None:
    with running() as live:
        base = f"http://127.0.0.1:{live.http_port}"
        time.sleep(0.3)
        state = httpx.get(f"{base}/api/state").json()
        assert state["tracking"] == "lost" and state["head_m"] is None
        assert state["fighters"][0]["character"] == "master"
        health = httpx.get(f"{base}/api/health").json()
        assert health["ticks"] > 5 and health["status"] == "ok"
        deadline = time.monotonic() + 20  # strike planning warms up (every order once) at start
        while not httpx.get(f"{base}/api/health").json()["planner_ready"]:
            assert time.monotonic() < deadline, "strike planning never got ready"
            time.sleep(0.1)
        while not (health := httpx.get(f"{base}/api/health").json())["bodies_ready"]:
            assert time.monotonic() < deadline + 30, "the skinned bodies were never built"
            time.sleep(0.1)
        # what each tick cost to compute, beside how late it started
        assert 0.0 < health["tick_cost_p50_ms"] <= health["tick_cost_max_ms"] < 1e3
        assert health["tick_late_p50_ms"] is not None
        schema = httpx.get(f"{base}/openapi.json").json()
        assert "/api/orders" in schema["paths"]
        json.dumps(state)


def test_with_the_simulated_user_the_fighter_steps_to_keep_in_range() -> None:
    with running(replay=True) as live:
        _texts, frames = asyncio.run(_collect(live.http_port, 4.0))
        state = httpx.get(f"http://127.0.0.1:{live.http_port}/api/state").json()
    assert frames[-1].tracking == wire.TrackingStatus.OK
    roots = np.array([f.fighters[0].root_position_m for f in frames])
    assert np.ptp(roots[:, [0, 2]], axis=0).max() > 0.1  # it moved on the floor
    assert wire.FighterState.MOVING in {f.fighters[0].state for f in frames}
    assert state["fighters"][0]["distance_m"] < 2.0


def test_vrpn_tracker_feeds_the_head() -> None:
    from tests.input.vrpn_server import VrpnTestServer

    async def scenario() -> None:
        vrpn = VrpnTestServer("Head0")
        port = await vrpn.start()
        try:
            with running(vrpn=(f"Head0@tcp://127.0.0.1:{port}",)) as live:
                assert not live.server.cfg.replay_enabled  # a tracker is configured
                await asyncio.wait_for(vrpn.client_ready.wait(), 10)
                for _ in range(20):
                    await vrpn.send_pose(0, (0.2, 1.55, -0.1), (0.0, 0.0, 0.0, 1.0))
                    await asyncio.sleep(0.01)
                async with httpx.AsyncClient() as http:
                    state = (await http.get(f"http://127.0.0.1:{live.http_port}/api/state")).json()
                np.testing.assert_allclose(state["head_m"], [0.2, 1.55, -0.1], atol=1e-9)
        finally:
            await vrpn.stop()

    asyncio.run(scenario())


def test_the_stream_is_not_deflated_though_the_viewer_offers_it() -> None:
    """Rotations as float32 do not compress; deflating every frame once per viewer cost the
    fan-out most of its time, so the server declines permessage-deflate."""

    async def handshake(port: int) -> tuple[str | None, str | None]:
        url = f"ws://127.0.0.1:{port}/ws/stream"
        async with websockets.connect(url, compression="deflate") as ws:
            assert ws.request is not None and ws.response is not None
            offered = ws.request.headers.get("Sec-WebSocket-Extensions")
            return offered, ws.response.headers.get("Sec-WebSocket-Extensions")

    with running() as live:
        offered, accepted = asyncio.run(handshake(live.http_port))
    assert offered is not None and "permessage-deflate" in offered
    assert accepted is None
