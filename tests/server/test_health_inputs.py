"""``/api/health`` tells how each input source is doing, with real peers on loopback.

A VRPN test server stopped mid-run makes the server degraded with the tracker disconnected,
and restarted makes it ok again; OSC datagrams are counted (packets and rejects); the
simulated user is a source of its own; a silent tracker degrades the status; a refused
order's reason is in the session log.
"""

from __future__ import annotations

import asyncio
import contextlib
import socket
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx
from pythonosc.udp_client import SimpleUDPClient

from sparring.bench.live import Live, running
from sparring.server import record
from tests.input.vrpn_server import VrpnTestServer

AUTH = {"Authorization": "Bearer test-token"}
HEAD = (0.0, 1.6, 1.2)


def _health(live: Live) -> dict[str, Any]:
    out: dict[str, Any] = httpx.get(f"http://127.0.0.1:{live.http_port}/api/health").json()
    return out


def _source(health: dict[str, Any], prefix: str) -> dict[str, Any]:
    (found,) = [s for s in health["inputs"] if s["name"].startswith(prefix)]
    return found


async def _until(live: Live, ok: Callable[[dict[str, Any]], bool], timeout_s: float = 20.0) -> Any:
    """The first health answer for which ``ok`` holds (polled without blocking the loop)."""
    end = time.monotonic() + timeout_s
    async with httpx.AsyncClient() as http:
        while True:
            h = (await http.get(f"http://127.0.0.1:{live.http_port}/api/health")).json()
            if ok(h):
                return h
            assert time.monotonic() < end, h
            await asyncio.sleep(0.05)


async def _poses(vrpn: VrpnTestServer) -> None:
    """The tracker's head, 100 times a second (to whoever is connected)."""
    while True:
        with contextlib.suppress(ConnectionError):
            await vrpn.send_pose(0, HEAD, (0.0, 0.0, 0.0, 1.0))
        await asyncio.sleep(0.01)


def test_a_vrpn_outage_is_degraded_and_its_end_is_ok_again() -> None:
    async def scenario() -> None:
        vrpn = VrpnTestServer("Head0")
        port = await vrpn.start()
        url = f"Head0@tcp://127.0.0.1:{port}"
        with running(vrpn=(url,)) as live:
            feed = asyncio.create_task(_poses(vrpn))
            h = await _until(live, lambda h: h["status"] == "ok")
            up = _source(h, "vrpn Head0@127.0.0.1")
            assert up["connected"] and up["packets"] > 0 and up["transport"] == "tcp"
            await vrpn.stop()
            h = await _until(live, lambda h: h["status"] == "degraded")
            assert not _source(h, "vrpn")["connected"]
            assert any("disconnected" in reason for reason in h["degraded"]), h["degraded"]
            await asyncio.sleep(0.3)  # down for a while: the client retries and fails
            await vrpn.start(port)
            h = await _until(live, lambda h: h["status"] == "ok")
            assert _source(h, "vrpn")["connected"] and h["degraded"] == []
            feed.cancel()
            await vrpn.stop()

    asyncio.run(asyncio.wait_for(scenario(), 60))


def test_osc_packets_and_rejects_are_counted_and_a_silent_tracker_degrades() -> None:
    with running() as live:
        h = _health(live)
        assert h["status"] == "ok" and h["head_sample_age_s"] is None  # no tracker yet
        osc, dtrack = _source(h, "osc"), _source(h, "dtrack")
        assert osc["connected"] and dtrack["connected"]  # bound
        assert (osc["packets"], osc["rejected"], osc["last_packet_age_s"]) == (0, 0, None)
        client = SimpleUDPClient("127.0.0.1", live.osc_port)
        for _ in range(20):
            client.send_message("/tracker/head/pose", [*HEAD, 0.0, 0.0, 0.0, 1.0])
        junk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for _ in range(5):
            junk.sendto(b"not osc at all", ("127.0.0.1", live.osc_port))
        junk.close()
        deadline = time.monotonic() + 10
        while _source(_health(live), "osc")["packets"] < 25:
            assert time.monotonic() < deadline, _health(live)
            time.sleep(0.02)
        osc = _source(_health(live), "osc")
        assert (osc["packets"], osc["rejected"]) == (25, 5)
        assert osc["last_packet_age_s"] is not None and osc["last_packet_age_s"] >= 0.0
        assert _source(_health(live), "dtrack")["packets"] == 0
        # The head was seen, then nothing: past the tracking's stale time it is degraded.
        while (h := _health(live))["status"] != "degraded":
            assert time.monotonic() < deadline, h
            time.sleep(0.05)
        assert h["head_sample_age_s"] > live.server.cfg.tracking.lost_after_s
        assert any("no head sample" in reason for reason in h["degraded"]), h["degraded"]


def test_the_simulated_user_is_a_source() -> None:
    with running(replay=True) as live:
        deadline = time.monotonic() + 10
        while (h := _health(live))["status"] != "ok" or h["head_sample_age_s"] is None:
            assert time.monotonic() < deadline, h
            time.sleep(0.05)
        replay = _source(h, "replay")
        assert replay["connected"] and replay["packets"] > 0 and replay["transport"] == "internal"
        assert _source(h, "osc")["packets"] > 0  # it sends real datagrams to our OSC port


def test_a_refused_order_s_reason_is_in_the_session_log(tmp_path: Path) -> None:
    with running(record_dir=str(tmp_path)) as live:
        r = httpx.post(
            f"http://127.0.0.1:{live.http_port}/api/orders",
            json={"order": "kick-left"},
            headers=AUTH,
        )
        assert r.status_code == 409
        reason = r.json()["reason"]
        ticks = live.server.ticks
        while live.server.ticks < ticks + 3:  # the tick that logs the refusal's event
            time.sleep(0.02)
    (log,) = tmp_path.glob("session-*.jsonl")
    refused = [r for r in record.read(log) if r["k"] == "event" and r["kind"] == "order_refused"]
    assert [(r["order"], r["reason"]) for r in refused] == [("kick-left", reason)]
    assert reason.startswith("tracking lost")
