"""The supervisor WebSocket on a real server: one reply per message, token first, counted."""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from websockets.sync.client import ClientConnection, connect

from sparring.bench.live import Live, running

REPLIES = ("auth", "answer", "error")


@pytest.fixture(scope="module")
def live() -> Iterator[Live]:
    with running(ws_rate_hz=1e6, max_body_bytes=2048) as server:
        yield server


def _open(live: Live, **kw: Any) -> ClientConnection:
    return connect(f"ws://127.0.0.1:{live.http_port}/ws/supervisor", **kw)


def reply(ws: ClientConnection, message: str | bytes) -> dict[str, Any]:
    """Send one message and return the server's reply to it (skipping pushed state/events)."""
    ws.send(message)
    while True:
        msg = json.loads(ws.recv(timeout=5))
        if msg["type"] in REPLIES:
            return msg  # type: ignore[no-any-return]


def _rejects(live: Live) -> dict[str, int]:
    health = httpx.get(f"http://127.0.0.1:{live.http_port}/api/health").json()
    out: dict[str, int] = health["rejected"].get("supervisor", {})
    return out


def _character(live: Live) -> str:
    state = httpx.get(f"http://127.0.0.1:{live.http_port}/api/state").json()
    return str(state["fighters"][0]["character"])


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=12,
)
typed = st.fixed_dictionaries(
    {"type": st.sampled_from(["order", "character", "auth", "hello", ""]) | st.text(max_size=10)},
    optional={
        "order": st.sampled_from(["kick-left", "punch-right", "headbutt"]) | json_values,
        "name": st.sampled_from(["kid", "master", "nobody"]) | json_values,
        "fighter": st.sampled_from([0, 1, -1, 70000, True]) | json_values,
        "token": st.text(max_size=30),
    },
)
messages = (
    typed.map(json.dumps)
    | json_values.map(json.dumps)
    | st.text(max_size=200)
    | st.binary(max_size=64)
    | st.integers(1, 40).map(lambda n: "[" * n * 100)  # deep nesting
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(message=messages)
def test_without_the_token_every_message_gets_a_reply_and_nothing_is_executed(
    live: Live, message: str | bytes
) -> None:
    with _open(live) as ws:
        answer = reply(ws, message)
        assert answer["type"] in REPLIES
        if answer["type"] == "answer":
            assert answer["accepted"] is False and answer["reason"] == "supervisor token required"
        if answer["type"] == "auth":
            assert answer["ok"] is False
        if answer["type"] == "error":
            assert isinstance(answer["reason"], str) and answer["reason"]
        # The connection is still usable after anything.
        assert reply(ws, '{"type": "ping"}')["type"] == "error"
    assert _character(live) == "master"


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(message=messages)
def test_with_the_token_answers_are_accepted_or_give_a_reason(
    live: Live, message: str | bytes
) -> None:
    with _open(live, additional_headers={"Authorization": "Bearer test-token"}) as ws:
        answer = reply(ws, message)
        assert answer["type"] in REPLIES
        if answer["type"] == "answer":
            assert isinstance(answer["accepted"], bool)
            if not answer["accepted"]:
                assert isinstance(answer["reason"], str) and answer["reason"]
        assert reply(ws, '{"type": "ping"}')["type"] == "error"


def test_the_token_in_the_header_or_in_an_auth_message(live: Live) -> None:
    order = json.dumps({"type": "order", "order": "punch-left"})
    with _open(live) as ws:
        assert reply(ws, order)["reason"] == "supervisor token required"
        assert reply(ws, json.dumps({"type": "auth", "token": "nope"})) == {
            "type": "auth",
            "ok": False,
        }
        assert reply(ws, json.dumps({"type": "auth", "token": "test-token"})) == {
            "type": "auth",
            "ok": True,
        }
        refused = reply(ws, order)  # executed now: the world refuses (no head is tracked)
        assert refused["type"] == "answer" and refused["reason"] == "tracking lost: no target"
        kid = reply(ws, json.dumps({"type": "character", "name": "kid"}))
        assert kid["accepted"] is True
    assert _character(live) == "kid"
    with _open(live, additional_headers={"Authorization": "Bearer test-token"}) as ws:
        assert reply(ws, json.dumps({"type": "character", "name": "master"}))["accepted"]
    assert _character(live) == "master"
    with _open(live, additional_headers={"Authorization": "Bearer test-tokem"}) as ws:
        assert reply(ws, json.dumps({"type": "character", "name": "kid"}))["accepted"] is False
    assert _character(live) == "master"


def test_bad_messages_are_counted_by_reason(live: Live) -> None:
    before = _rejects(live)
    with _open(live, additional_headers={"Authorization": "Bearer test-token"}) as ws:
        cases = [
            ("not json", "bad-json"),
            (b"\x00\x01", "binary-message"),
            ("x" * 3000, "oversize"),
            (json.dumps({"type": "dance"}), "unknown-type"),
            (json.dumps({"type": "order", "order": "headbutt"}), "bad-order"),
            (json.dumps({"type": "order", "order": "kick-left", "fighter": "0"}), "bad-fighter"),
            (json.dumps({"type": "character", "name": ""}), "bad-character"),
            (json.dumps({"type": "character", "name": "nobody"}), "bad-character"),
        ]
        for message, _ in cases:
            answer = reply(ws, message)
            assert answer["type"] in ("error", "answer") and answer["reason"]
    after = _rejects(live)
    want: dict[str, int] = {}
    for _, reason in cases:
        want[reason] = want.get(reason, 0) + 1
    for reason, n in want.items():
        assert after.get(reason, 0) - before.get(reason, 0) == n, reason


def test_a_flood_is_rate_limited_and_the_connection_stays_usable() -> None:
    with running(ws_rate_hz=20.0) as live, _open(live) as ws:
        n = 400
        for _ in range(n):
            ws.send('{"type": "ping"}')
        reasons = []
        while len(reasons) < n:
            msg = json.loads(ws.recv(timeout=5))
            if msg["type"] == "error":
                reasons.append(msg["reason"])
        limited = sum("messages/s" in r for r in reasons)
        assert 0 < limited < n  # a burst of 40 got through, most of the rest did not
        assert _rejects(live)["rate-limited"] == limited
