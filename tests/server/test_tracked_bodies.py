"""The user's bodies by name from every tracker source, with real peers on loopback.

OSC names a body in its address, DTrack by its 6d id (``tracking.dtrack_bodies``), VRPN by
its sensor number (``tracking.vrpn_sensors``); ``/api/state`` reports every tracked body
where it was sent.
"""

from __future__ import annotations

import asyncio
import socket
import time
from typing import Any

import httpx
import numpy as np
from pythonosc.udp_client import SimpleUDPClient

from sparring.bench.live import Live, running
from sparring.clients.tracker_replay import sender
from tests.input.vrpn_server import VrpnTestServer

PLACES = {
    "head": (0.1, 1.6, 1.2),
    "hand_left": (-0.2, 1.4, 0.95),
    "hand_right": (0.25, 1.35, 1.0),
}
IDENTITY = (0.0, 0.0, 0.0, 1.0)


def _bodies(live: Live) -> dict[str, Any]:
    state = httpx.get(f"http://127.0.0.1:{live.http_port}/api/state").json()
    out: dict[str, Any] = state["bodies"]
    return out


def _until_all_placed(live: Live, timeout_s: float = 10.0) -> dict[str, Any]:
    end = time.monotonic() + timeout_s
    while True:
        bodies = _bodies(live)
        if set(PLACES) <= set(bodies):
            return bodies
        assert time.monotonic() < end, bodies
        time.sleep(0.02)


def _assert_placed(bodies: dict[str, Any]) -> None:
    for name, place in PLACES.items():
        assert bodies[name]["tracking"] == "ok", bodies
        np.testing.assert_allclose(bodies[name]["pos_m"], place, atol=1e-4)


def test_osc_bodies_by_address_reach_the_state() -> None:
    with running() as live:
        client = SimpleUDPClient("127.0.0.1", live.osc_port)
        for _ in range(5):
            for name, place in PLACES.items():
                client.send_message(f"/tracker/{name}/pose", [*place, *IDENTITY])
            time.sleep(0.01)
        _assert_placed(_until_all_placed(live))


def test_dtrack_bodies_by_id_reach_the_state() -> None:
    ids = {"head": 3, "hand_left": 5, "hand_right": 4}
    with running(tracking={"dtrack_bodies": ids}) as live:
        out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        encoders = {name: sender.dtrack_pose_datagram(i) for name, i in ids.items()}
        for k in range(5):
            for name, place in PLACES.items():
                dgram = encoders[name](k, k / 100, np.array(place), np.array(IDENTITY))
                out.sendto(dgram, ("127.0.0.1", live.server.dtrack_port))
            time.sleep(0.01)
        out.close()
        _assert_placed(_until_all_placed(live))


def test_vrpn_sensors_by_number_reach_the_state() -> None:
    sensors = {"head": 0, "hand_left": 2, "hand_right": 1}

    async def scenario() -> None:
        vrpn = VrpnTestServer("Tracker0")
        port = await vrpn.start()
        cfg = {"vrpn_sensors": sensors}
        with running(vrpn=(f"Tracker0@tcp://127.0.0.1:{port}",), tracking=cfg) as live:
            end = time.monotonic() + 20
            while time.monotonic() < end:
                for name, place in PLACES.items():
                    await vrpn.send_pose(sensors[name], place, IDENTITY)
                await asyncio.sleep(0.01)
                bodies = await asyncio.to_thread(_bodies, live)
                if set(PLACES) <= set(bodies):
                    break
            _assert_placed(bodies)
        await vrpn.stop()

    asyncio.run(asyncio.wait_for(scenario(), 60))


def test_an_unmapped_name_is_not_a_body_and_a_lost_hand_says_so() -> None:
    with running() as live:
        client = SimpleUDPClient("127.0.0.1", live.osc_port)
        client.send_message("/tracker/elbow/pose", [0.0, 1.0, 1.0, *IDENTITY])
        client.send_message("/tracker/hand_left/pose", [*PLACES["hand_left"], *IDENTITY])
        end = time.monotonic() + 10
        while "hand_left" not in (bodies := _bodies(live)):
            assert time.monotonic() < end, bodies
            time.sleep(0.02)
        assert "elbow" not in bodies
        time.sleep(live.server.cfg.tracking.lost_after_s + 0.1)
        assert _bodies(live)["hand_left"]["tracking"] == "lost"
