"""/ws/tracker on a real server with a real WebSocket client: the token first, poses move the
head, bad messages are answered and counted and the socket survives them, unless repeated;
one tracker at a time; floods and foreign origins are refused."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import httpx
import pytest
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import ClientConnection, connect

from sparring.bench.live import Live, running
from sparring.server.output import tracker
from sparring.server.output.tracker import MAX_BAD_IN_ROW, REPLACED

TRACKER_TOKEN = "tracker-test-token"


@pytest.fixture(scope="module")
def live() -> Iterator[Live]:
    with running(tracker_token=TRACKER_TOKEN, tracker_rate_hz=150.0) as server:
        yield server


def _get(live: Live, path: str) -> Any:
    return httpx.get(f"http://127.0.0.1:{live.http_port}{path}").json()


def _xr(live: Live) -> dict[str, Any]:
    (source,) = [s for s in _get(live, "/api/health")["inputs"] if s["name"] == "xr"]
    return source


def _rejects(live: Live) -> dict[str, int]:
    return _get(live, "/api/health")["rejected"].get("xr", {})


def _until(what: str, ok: Callable[[], Any], timeout_s: float = 10.0) -> Any:
    end = time.monotonic() + timeout_s
    while not (value := ok()):
        assert time.monotonic() < end, f"timed out waiting for {what}"
        time.sleep(0.05)
    return value


def _open(live: Live, **kw: Any) -> ClientConnection:
    return connect(f"ws://127.0.0.1:{live.http_port}/ws/tracker", **kw)


@contextmanager
def _authed(live: Live, token: str = TRACKER_TOKEN) -> Iterator[ClientConnection]:
    with _open(live) as ws:
        ws.send(json.dumps({"type": "auth", "token": token}))
        assert json.loads(ws.recv(timeout=5)) == {"type": "auth", "ok": True}
        yield ws


def _pose(head_m: list[float], hands: bool = True) -> str:
    bodies = [{"name": "head", "p": head_m, "q": [0.0, 1.0, 0.0, 0.0]}]
    if hands:
        bodies += [
            {"name": "hand_left", "p": [head_m[0] + 0.3, 1.2, head_m[2] - 0.3], "q": [0, 0, 0, 1]},
            {"name": "hand_right", "p": [head_m[0] - 0.3, 1.2, head_m[2] - 0.3], "q": [0, 0, 0, 1]},
        ]
    # The page's clock: milliseconds since the epoch, rising from one message to the next.
    return json.dumps({"type": "pose", "t_ms": time.time() * 1000.0, "bodies": bodies})


def _send_poses(ws: ClientConnection, head_m: list[float], n: int = 12) -> None:
    for _ in range(n):  # several agreeing samples: a jump is taken once confirmed
        ws.send(_pose(head_m))
        time.sleep(1 / 60)


def _head_near(live: Live, head_m: list[float], tol_m: float = 1e-4) -> bool:
    got = _get(live, "/api/state")["head_m"]
    return got is not None and max(abs(a - b) for a, b in zip(got, head_m, strict=True)) < tol_m


def _closed(ws: ClientConnection) -> ConnectionClosed:
    with pytest.raises(ConnectionClosed) as info:
        while True:
            ws.recv(timeout=5)
    return info.value


def test_a_socket_without_the_token_is_refused_and_moves_nothing(live: Live) -> None:
    before = _rejects(live).get("unauthorized", 0)
    source_before = _xr(live)
    for first in (_pose([1.0, 1.7, 0.5]), json.dumps({"type": "auth", "token": "wrong"})):
        with _open(live) as ws:
            ws.send(first)
            assert json.loads(ws.recv(timeout=5))["ok"] is False
            closed = _closed(ws)
            assert closed.rcvd is not None and closed.rcvd.code == 1008
    assert _rejects(live)["unauthorized"] == before + 2
    source = _xr(live)  # never the tracker: not in its numbers
    assert (source["packets"], source["rejected"]) == (
        source_before["packets"], source_before["rejected"]
    )  # fmt: skip
    assert not _head_near(live, [1.0, 1.7, 0.5], tol_m=0.05)
    assert not _xr(live)["connected"]


def test_a_socket_that_shows_no_token_in_time_is_closed(
    live: Live, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(tracker, "AUTH_TIMEOUT_S", 0.3)  # the server runs in this process
    before = _rejects(live).get("auth-timeout", 0)
    with _open(live) as ws:
        assert json.loads(ws.recv(timeout=5)) == tracker.REFUSED
        closed = _closed(ws)
    assert closed.rcvd is not None and closed.rcvd.code == 1008
    assert _rejects(live)["auth-timeout"] == before + 1


def test_good_poses_move_the_head_and_are_counted(live: Live) -> None:
    before = _xr(live)["packets"]
    with _authed(live) as ws:
        assert _until("xr connected", lambda: _xr(live)["connected"])
        _send_poses(ws, [0.4, 1.65, 0.8])
        _until("the head at the sent place", lambda: _head_near(live, [0.4, 1.65, 0.8]))
        _send_poses(ws, [0.42, 1.64, 0.78])  # walking on
        _until("the head to follow", lambda: _head_near(live, [0.42, 1.64, 0.78]))
        xr = _until("24 packets", lambda: (s := _xr(live))["packets"] >= before + 24 and s)
        assert xr["transport"] == "websocket" and xr["last_packet_age_s"] < 5.0
    assert _until("xr disconnected", lambda: not _xr(live)["connected"])
    assert _get(live, "/api/state")["tracking"] in ("ok", "lost")


def test_the_supervisor_token_in_the_header_is_a_tracker_token_too(live: Live) -> None:
    with _open(live, additional_headers={"Authorization": "Bearer test-token"}) as ws:
        assert json.loads(ws.recv(timeout=5)) == {"type": "auth", "ok": True}
        _send_poses(ws, [-0.3, 1.5, 0.6])
        _until("the head at the sent place", lambda: _head_near(live, [-0.3, 1.5, 0.6]))


def test_bad_messages_are_answered_and_counted_and_the_socket_goes_on(live: Live) -> None:
    bad: list[tuple[str | bytes, str]] = [
        ("{", "bad-json"),
        (json.dumps({"type": "pose", "t_ms": 1, "bodies": [{"name": "tail"}]}), "unknown-body"),
        (_pose([0.0, 1.6, 0.0]).replace('"q": [0.0, 1.0', '"q": [0.0, 2.0'), "bad-quaternion"),
        (b"\x01\x02", "binary-message"),
    ]
    before = _rejects(live)
    rejected = _xr(live)["rejected"]
    with _authed(live) as ws:
        for message, reason in bad:
            ws.send(message)
            reply = json.loads(ws.recv(timeout=5))
            assert reply["type"] == "error" and reply["reason"] == reason and reply["detail"]
        _send_poses(ws, [0.1, 1.55, 0.3])
        _until("the head after the bad messages", lambda: _head_near(live, [0.1, 1.55, 0.3]))
    after = _rejects(live)
    for _, reason in bad:
        assert after[reason] == before.get(reason, 0) + 1
    assert _xr(live)["rejected"] == rejected + len(bad)


def test_a_socket_that_sends_only_bad_messages_is_closed(live: Live) -> None:
    with _authed(live) as ws:
        for _ in range(MAX_BAD_IN_ROW):
            ws.send('{"type": "pose"}')
        closed = _closed(ws)
    assert closed.rcvd is not None and closed.rcvd.code == 1008
    assert "bad messages in a row" in closed.rcvd.reason
    assert _rejects(live)["bad-messages-closed"] >= 1


def test_the_newest_tracker_takes_over_and_the_one_before_is_closed(live: Live) -> None:
    with _authed(live) as old, _authed(live) as new:
        old.send(_pose([0.9, 1.6, 0.9]))
        closed = _closed(old)
        assert closed.rcvd is not None and closed.rcvd.code == REPLACED
        _send_poses(new, [0.2, 1.6, 0.5])
        _until("the newer tracker's head", lambda: _head_near(live, [0.2, 1.6, 0.5]))
        assert _xr(live)["connected"]


def test_a_flood_is_closed(live: Live) -> None:
    with _authed(live) as ws:
        # The close comes either while the flood is still being sent, or after it: both
        # count (CI once saw the second, which the test read as no close at all).
        try:
            for _ in range(2000):
                ws.send(_pose([0.2, 1.6, 0.5], hands=False))
        except ConnectionClosed as exc:
            closed = exc
        else:
            closed = _closed(ws)
    assert closed.rcvd is not None and closed.rcvd.code == 1008
    assert _rejects(live)["flood-closed"] >= 1


def test_a_foreign_page_cannot_open_the_tracker(live: Live) -> None:
    before = _rejects(live).get("cross-origin", 0)
    with pytest.raises(InvalidStatus) as info:
        _open(live, origin="http://evil.example")
    assert info.value.response.status_code == 403
    assert _rejects(live)["cross-origin"] == before + 1


def test_the_default_simulated_user_stops_when_a_headset_connects() -> None:
    with running(replay=None, tracker_token=TRACKER_TOKEN) as simulated:
        assert _until("the simulated user", lambda: _replay_running(simulated))
        with _authed(simulated) as ws:
            assert _until("the simulated user to stop", lambda: not _replay_running(simulated))
            _send_poses(ws, [0.6, 1.6, -0.2], n=40)  # the other source's grace: lost_after_s / 2
            _until("the headset's head", lambda: _head_near(simulated, [0.6, 1.6, -0.2]))


def _replay_running(live: Live) -> bool:
    (replay,) = [s for s in _get(live, "/api/health")["inputs"] if s["name"] == "replay"]
    return bool(replay["connected"])
