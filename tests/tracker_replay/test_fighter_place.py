"""Reading the fighter's head from /api/state: a real HTTP server on a free port, an old
server without head_m, a state without fighters, and no server at all."""

from __future__ import annotations

import asyncio
import json
import logging
import socket
import threading
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

import numpy as np
import pytest

from sparring.clients.tracker_replay.fighter_place import (
    DEFAULT_FIGHTER_AT,
    GUARD_HEAD_H,
    FighterPlace,
    head_from_state,
)

STATE: dict[str, Any] = {
    "server_time_s": 12.5,
    "fighters": [
        {"id": 0, "root_m": [0.1, 0.0, 0.9], "yaw_rad": 3.1, "height_m": 1.75,
         "head_m": [0.12, 1.46, 0.84]},
        {"id": 1, "root_m": [1.3, 0.0, 0.9], "yaw_rad": 3.1, "height_m": 1.45,
         "head_m": [1.3, 1.15, 0.84]},
    ],
}  # fmt: skip


class StateServer:
    """``GET /api/state`` answers ``self.state`` as JSON (anything else: 404)."""

    def __init__(self, state: dict[str, Any]) -> None:
        self.state = state
        outer = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:
                if self.path != "/api/state":
                    self.send_error(404)
                    return
                body = json.dumps(outer.state).encode()
                self.send_response(200)
                self.send_header("content-type", "application/json")
                self.send_header("content-length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, format: str, *args: Any) -> None:
                pass

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}"
        self._thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)
        self._thread.start()

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
        self._thread.join()


@pytest.fixture
def server() -> Iterator[StateServer]:
    s = StateServer(STATE)
    yield s
    s.close()


def closed_port() -> int:
    """A loopback port nobody listens on (bound, then released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_the_first_fighters_head_is_read_from_a_live_server(server: StateServer) -> None:
    place = FighterPlace(server.url, fallback_m=(9.0, 9.0, 9.0))
    assert asyncio.run(place.poll_once()) is True
    assert place.live
    np.testing.assert_array_equal(place.head_m, [0.12, 1.46, 0.84])
    server.state = {"fighters": [{**STATE["fighters"][0], "head_m": [0.0, 1.5, 0.7]}]}
    assert asyncio.run(place.poll_once())
    np.testing.assert_array_equal(place.head_m, [0.0, 1.5, 0.7])  # follows the fighter


def test_a_server_without_head_m_gives_the_head_from_root_and_height(server: StateServer) -> None:
    old = {k: v for k, v in STATE["fighters"][0].items() if k != "head_m"}
    server.state = {"fighters": [old]}
    place = FighterPlace(server.url)
    assert asyncio.run(place.poll_once())
    np.testing.assert_allclose(place.head_m, [0.1, GUARD_HEAD_H * 1.75, 0.9])


def test_no_server_keeps_the_fixed_place_and_warns_once(caplog: pytest.LogCaptureFixture) -> None:
    place = FighterPlace(f"http://127.0.0.1:{closed_port()}")
    with caplog.at_level(logging.WARNING):
        assert not asyncio.run(place.poll_once())
        assert not asyncio.run(place.poll_once())
    np.testing.assert_array_equal(place.head_m, DEFAULT_FIGHTER_AT)
    assert not place.live
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1 and "cannot read" in warnings[0].getMessage()


def test_a_server_that_goes_away_leaves_the_last_place_read() -> None:
    server = StateServer(STATE)
    place = FighterPlace(server.url)
    assert asyncio.run(place.poll_once())
    server.close()
    assert not asyncio.run(place.poll_once())
    np.testing.assert_array_equal(place.head_m, [0.12, 1.46, 0.84])


def test_no_url_asks_nobody() -> None:
    place = FighterPlace(None, fallback_m=(0.0, 1.5, 1.0))
    assert not asyncio.run(place.poll_once())
    np.testing.assert_array_equal(place.head_m, [0.0, 1.5, 1.0])


@pytest.mark.parametrize(
    "state",
    [
        {},
        {"fighters": []},
        {"fighters": "x"},
        {"fighters": [{"head_m": [0.0, "a", 1.0]}]},
        {"fighters": [{"head_m": [0.0, 1.0]}]},
        {"fighters": [{"head_m": [0.0, float("nan"), 1.0]}]},
        {"fighters": [{"root_m": [0.0, 0.0, 1.0]}]},  # no height
        {"fighters": [{"root_m": [0.0, 0.0, 1.0], "height_m": "tall"}]},
    ],
)
def test_a_state_without_a_usable_fighter_gives_no_head(state: dict[str, Any]) -> None:
    assert head_from_state(state) is None


def test_a_state_without_fighters_is_warned_about(
    server: StateServer, caplog: pytest.LogCaptureFixture
) -> None:
    server.state = {"fighters": []}
    place = FighterPlace(server.url)
    with caplog.at_level(logging.WARNING):
        assert not asyncio.run(place.poll_once())
    assert "no fighter" in caplog.text
