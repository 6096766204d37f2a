"""DNS rebinding: requests and WebSocket handshakes for another host than this server's are
refused (400) and counted; the supervisor socket says nothing before the token."""

from __future__ import annotations

import json
import socket
from collections.abc import Iterator

import httpx
import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import ClientConnection, connect

from sparring.bench.live import Live, running
from sparring.server import config
from sparring.server.output import hosts

EVIL = "evil.example"


@pytest.fixture(scope="module")
def live() -> Iterator[Live]:
    with running(allowed_hosts=("sparring.lab.example",)) as server:
        yield server


def _get(live: Live, path: str, host: str) -> httpx.Response:
    # A rebound name sends its own Origin too: same-origin as far as the Origin check sees.
    headers = {"Host": host, "Origin": f"http://{host}"}
    return httpx.get(f"http://127.0.0.1:{live.http_port}{path}", headers=headers)


def _ws(live: Live, path: str, host: str) -> ClientConnection:
    """A WebSocket to our port whose handshake names ``host`` (as a rebound name would)."""
    sock = socket.create_connection(("127.0.0.1", live.http_port), timeout=5)
    url = f"ws://{host}{path}"
    return connect(url, sock=sock, origin=f"http://{host}", open_timeout=5)  # type: ignore[arg-type]


def _rejects(live: Live) -> dict[str, dict[str, int]]:
    out: dict[str, dict[str, int]] = _get(live, "/api/health", "127.0.0.1").json()["rejected"]
    return out


@pytest.mark.parametrize("path", ["/api/state", "/api/health", "/supervisor", "/"])
def test_another_host_gets_400_on_http_and_is_counted(live: Live, path: str) -> None:
    before = _rejects(live).get("http", {}).get("bad-host", 0)
    for host in (EVIL, f"{EVIL}:{live.http_port}"):
        r = _get(live, path, host)
        assert r.status_code == 400 and "host" in r.text.lower()
    assert _rejects(live)["http"]["bad-host"] == before + 2


@pytest.mark.parametrize(
    ("path", "source"), [("/ws/stream", "viewer"), ("/ws/supervisor", "supervisor")]
)
def test_another_host_is_refused_on_websocket_handshakes(
    live: Live, path: str, source: str
) -> None:
    before = _rejects(live).get(source, {}).get("bad-host", 0)
    with pytest.raises(InvalidStatus) as info:
        _ws(live, path, f"{EVIL}:{live.http_port}")
    assert info.value.response.status_code == 400
    assert _rejects(live)[source]["bad-host"] == before + 1


def test_this_servers_own_names_are_served_with_any_port(live: Live) -> None:
    port = live.http_port
    names = ["localhost", "127.0.0.1", "[::1]", "sparring.lab.example", *hosts.machine_names()]
    for name in names:
        for host in (name, f"{name}:{port}", f"{name}:80"):
            assert _get(live, "/api/state", host).status_code == 200, host
    with _ws(live, "/ws/stream", f"localhost:{port}") as ws:
        assert json.loads(ws.recv(timeout=5))["type"] == "hello"


def test_the_supervisor_socket_sends_nothing_before_the_token(live: Live) -> None:
    with _ws(live, "/ws/supervisor", f"127.0.0.1:{live.http_port}") as ws:
        with pytest.raises(TimeoutError):
            ws.recv(timeout=1.0)  # ten states would have come by now before this change
        ws.send(json.dumps({"type": "auth", "token": "wrong"}))
        assert json.loads(ws.recv(timeout=5)) == {"type": "auth", "ok": False}
        with pytest.raises(TimeoutError):
            ws.recv(timeout=0.5)
        ws.send(json.dumps({"type": "auth", "token": "test-token"}))
        assert json.loads(ws.recv(timeout=5)) == {"type": "auth", "ok": True}
        assert json.loads(ws.recv(timeout=5))["type"] in ("state", "event")
        ws.send(json.dumps({"type": "auth", "token": "taken back"}))
        while (msg := json.loads(ws.recv(timeout=5)))["type"] != "auth":
            pass  # a state already on its way
        assert msg == {"type": "auth", "ok": False}
        with pytest.raises(TimeoutError):
            ws.recv(timeout=0.5)


def test_default_hosts_follow_the_bound_address() -> None:
    lan = hosts.allowed_hosts(config.Config(host="192.168.1.20", allowed_hosts=("*.lab",)))
    assert {"192.168.1.20", "localhost", "127.0.0.1", "[::1]", "*.lab"} <= set(lan)
    assert "[fe80::1]" in hosts.allowed_hosts(config.Config(host="fe80::1"))
    assert "0.0.0.0" not in hosts.allowed_hosts(config.Config(host="0.0.0.0"))


@pytest.mark.parametrize(
    ("header", "literal"),
    [("10.0.0.5", True), ("10.0.0.5:8000", True), ("[fe80::1]:8000", True), ("[::1]", True),
     ("evil.example", False), ("evil.example:8000", False), ("10.0.0.5.evil.example", False),
     ("", False)],
)  # fmt: skip
def test_ip_literals_are_told_from_names(header: str, literal: bool) -> None:
    assert hosts.ip_literal(header) is literal
