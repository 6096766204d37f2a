"""Access on a real server: same origin only, read-only viewers, OSC orders from the allow-list,
and a warning when binding beyond loopback without a token."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from pythonosc.osc_message_builder import OscMessageBuilder
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

from sparring.bench.live import Live, free_tcp_port, running, subprocess_server
from tests.server import serve_process

AUTH = {"Authorization": "Bearer test-token"}
EVIL = "http://evil.example"


@pytest.fixture(scope="module")
def live() -> Iterator[Live]:
    with running(ws_rate_hz=10.0) as server:
        yield server


def _base(live: Live) -> str:
    return f"http://127.0.0.1:{live.http_port}"


def _rejects(port: int, source: str) -> dict[str, int]:
    health = httpx.get(f"http://127.0.0.1:{port}/api/health").json()
    out: dict[str, int] = health["rejected"].get(source, {})
    return out


def _character(port: int) -> str:
    return str(httpx.get(f"http://127.0.0.1:{port}/api/state").json()["fighters"][0]["character"])


# -- CORS: the server's own origin only ---------------------------------------------


def test_a_cross_origin_preflight_is_refused(live: Live) -> None:
    r = httpx.options(
        f"{_base(live)}/api/orders",
        headers={
            "Origin": EVIL,
            "Access-Control-Request-Method": "POST",
            "Access-Control-Request-Headers": "authorization, content-type",
        },
    )
    assert r.status_code == 403
    assert not any(h.startswith("access-control-allow") for h in r.headers)


def test_a_cross_origin_request_is_refused_and_not_executed(live: Live) -> None:
    before = _rejects(live.http_port, "http").get("cross-origin", 0)
    r = httpx.post(
        f"{_base(live)}/api/character",
        json={"name": "kid"},
        headers={**AUTH, "Origin": EVIL},
    )
    assert r.status_code == 403 and "access-control-allow-origin" not in r.headers
    assert _character(live.http_port) == "master"
    assert _rejects(live.http_port, "http")["cross-origin"] == before + 1


def test_same_origin_works_with_and_without_an_origin_header(live: Live) -> None:
    own = _base(live)
    pre = httpx.options(
        f"{own}/api/orders", headers={"Origin": own, "Access-Control-Request-Method": "POST"}
    )
    assert pre.status_code == 204 and pre.headers["access-control-allow-origin"] == own
    for headers in ({**AUTH, "Origin": own}, AUTH):
        r = httpx.post(f"{own}/api/character", json={"name": "master"}, headers=headers)
        assert r.status_code == 202 and r.json()["accepted"]
    assert httpx.get(f"{own}/api/state", headers={"Origin": own}).status_code == 200


@pytest.mark.parametrize("path", ["/ws/supervisor", "/ws/stream"])
def test_cross_origin_websockets_are_refused(live: Live, path: str) -> None:
    url = f"ws://127.0.0.1:{live.http_port}{path}"
    with pytest.raises(InvalidStatus) as info:
        connect(url, origin=EVIL)  # type: ignore[arg-type]
    assert info.value.response.status_code == 403
    # Same origin: the viewer gets its hello; the supervisor its state, given the token.
    with connect(url, origin=_base(live), additional_headers=AUTH) as ws:  # type: ignore[arg-type]
        assert json.loads(ws.recv(timeout=5))["type"] in ("hello", "state")


# -- viewers are read-only -----------------------------------------------------------


def test_what_a_viewer_sends_is_ignored_and_counted(live: Live) -> None:
    before = _rejects(live.http_port, "viewer").get("ignored-message", 0)
    url = f"ws://127.0.0.1:{live.http_port}/ws/stream"
    with connect(url) as ws:
        assert json.loads(ws.recv(timeout=5))["type"] == "hello"
        ws.send(json.dumps({"type": "order", "order": "punch-left", "token": "test-token"}))
        ws.send(b"\x00" * 100)
        ws.send(json.dumps({"type": "character", "name": "kid"}))
        frames = sum(isinstance(ws.recv(timeout=5), bytes) for _ in range(20))
        assert frames >= 15  # still streaming
    assert _character(live.http_port) == "master"
    deadline = time.monotonic() + 5
    while _rejects(live.http_port, "viewer").get("ignored-message", 0) < before + 3:
        assert time.monotonic() < deadline, "the viewer's messages were not counted"
        time.sleep(0.05)


def test_a_viewer_that_keeps_sending_is_closed_and_the_others_stream_on(live: Live) -> None:
    url = f"ws://127.0.0.1:{live.http_port}/ws/stream"
    with connect(url) as calm, connect(url) as chatty:
        with pytest.raises(ConnectionClosed) as info:
            for _ in range(2000):
                chatty.send("hello?")
                time.sleep(0.001)
            while True:
                chatty.recv(timeout=5)
        assert info.value.rcvd is not None and info.value.rcvd.code == 1008
        got = [calm.recv(timeout=5) for _ in range(30)]
        assert sum(isinstance(m, bytes) for m in got) >= 20
    assert _rejects(live.http_port, "viewer")["flood-closed"] >= 1


# -- OSC orders only from the allow-list -------------------------------------------------


def _osc_character(name: str) -> bytes:
    b = OscMessageBuilder("/fighter/character")
    b.add_arg(name)
    return bytes(b.build().dgram)


def _send_from(source_ip: str, port: int, data: bytes) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((source_ip, 0))
        s.sendto(data, ("127.0.0.1", port))


def _wait_for(predicate: object, what: str, timeout_s: float = 5.0) -> None:
    end = time.monotonic() + timeout_s
    while not predicate():  # type: ignore[operator]
        assert time.monotonic() < end, what
        time.sleep(0.05)


def test_sparring_serve_takes_osc_orders_only_from_its_allow_list(tmp_path: Path) -> None:
    # 127.0.0.2 is another source on this machine's loopback: outside a /32 list of 127.0.0.1.
    cfg = tmp_path / "sparring.toml"
    cfg.write_text('osc_order_sources = ["127.0.0.1/32"]\n', encoding="utf-8")
    with subprocess_server("--no-replay", "--config", str(cfg)) as remote:
        port = remote.http_port
        for _ in range(3):
            _send_from("127.0.0.2", remote.osc_port, _osc_character("kid"))
        _wait_for(
            lambda: _rejects(port, "osc").get("command-not-allowed", 0) == 3,
            "orders from 127.0.0.2 were not counted as refused",
        )
        assert _character(port) == "master"
        _send_from("127.0.0.1", remote.osc_port, _osc_character("kid"))
        _wait_for(lambda: _character(port) == "kid", "an allowed OSC order was not executed")
        assert _rejects(port, "osc")["command-not-allowed"] == 3


def test_an_allow_list_without_loopback_refuses_local_osc_orders() -> None:
    with running(osc_order_sources=("10.0.0.0/8",)) as live:
        _send_from("127.0.0.1", live.osc_port, _osc_character("kid"))
        _wait_for(
            lambda: _rejects(live.http_port, "osc").get("command-not-allowed", 0) == 1,
            "the refused order was not counted",
        )
        assert _character(live.http_port) == "master"


# -- binding beyond loopback ---------------------------------------------------------------


def _serve_stderr(*args: str) -> tuple[str, str]:
    """Start ``sparring serve`` (HTTP only), wait until it answers, stop it; (stdout, stderr)."""
    port = free_tcp_port()
    env = {k: v for k, v in serve_process.environment().items() if not k.endswith("_TOKEN")}
    cmd = [sys.executable, "-m", "sparring.server.cli", "serve", "--http-port", str(port)]
    cmd += ["--osc-port", "0", "--dtrack-port", "0", "--no-replay", *args]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    try:
        end = time.monotonic() + 30
        while time.monotonic() < end and proc.poll() is None:
            try:
                if httpx.get(f"http://127.0.0.1:{port}/api/health", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.1)
    finally:
        proc.terminate()
        out, err = proc.communicate(timeout=10)
    return out.decode(), err.decode()


def test_binding_all_interfaces_without_a_token_warns() -> None:
    out, err = _serve_stderr("--host", "0.0.0.0")
    assert "supervisor: http://0.0.0.0:" in out and "?token=" in out
    assert "binding 0.0.0.0 with a generated token" in err
    assert "headset:    http://0.0.0.0:" in out and "/?tracker_token=" in out
    out, err = _serve_stderr(
        "--host", "0.0.0.0", "--token", "chosen-token", "--tracker-token", "chosen-too"
    )  # fmt: skip
    assert "?token=chosen-token" in out and "/?tracker_token=chosen-too" in out
    assert "binding" not in err
    out, err = _serve_stderr()
    assert "binding" not in err
