"""Non-finite numbers (NaN, Infinity, 1e400) in JSON bodies and WebSocket messages: a 422
(or an error reply) naming where they were, never a 500."""

from __future__ import annotations

import json
from collections.abc import Iterator

import httpx
import pytest
from websockets.sync.client import connect

from sparring.bench.live import Live, running

AUTH = {"Authorization": "Bearer test-token", "Content-Type": "application/json"}
LITERALS = ["1e400", "NaN", "-Infinity", "Infinity", "-1e999"]


@pytest.fixture(scope="module")
def live() -> Iterator[Live]:
    with running() as server:
        yield server


def _post(live: Live, path: str, body: str) -> httpx.Response:
    return httpx.post(f"http://127.0.0.1:{live.http_port}{path}", content=body, headers=AUTH)


def _rejects(live: Live, source: str) -> dict[str, int]:
    health = httpx.get(f"http://127.0.0.1:{live.http_port}/api/health").json()
    out: dict[str, int] = health["rejected"].get(source, {})
    return out


@pytest.mark.parametrize("literal", LITERALS)
def test_a_non_finite_fighter_in_an_order_is_422_naming_the_field(live: Live, literal: str) -> None:
    before = _rejects(live, "http").get("invalid-input", 0)
    r = _post(live, "/api/orders", f'{{"order": "kick-left", "fighter": {literal}}}')
    assert r.status_code == 422, r.text
    (error,) = r.json()["detail"]
    assert error["loc"] == ["body", "fighter"] and error["input"] == literal
    assert "fighter" in error["msg"] and "finite" in error["msg"]
    assert _rejects(live, "http")["invalid-input"] == before + 1


@pytest.mark.parametrize(
    ("path", "body", "loc"),
    [
        ("/api/orders", '{"order": NaN}', ["body", "order"]),
        ("/api/orders", '{"order": "kick-left", "extra": [1, {"x": -Infinity}]}',
         ["body", "extra", 1, "x"]),
        ("/api/character", '{"name": "kid", "fighter": 1e400}', ["body", "fighter"]),
        ("/api/character", "NaN", ["body"]),
    ],
)  # fmt: skip
def test_a_non_finite_number_anywhere_in_a_body_is_422_with_its_path(
    live: Live, path: str, body: str, loc: list[object]
) -> None:
    r = _post(live, path, body)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == loc


def test_finite_numbers_still_pass(live: Live) -> None:
    r = _post(live, "/api/character", '{"name": "master", "fighter": 0}')
    assert r.status_code == 202, r.text


@pytest.mark.parametrize("literal", LITERALS)
def test_a_non_finite_number_on_the_supervisor_socket_is_an_error_naming_the_field(
    live: Live, literal: str
) -> None:
    url = f"ws://127.0.0.1:{live.http_port}/ws/supervisor"
    with connect(url, additional_headers={"Authorization": "Bearer test-token"}) as ws:
        ws.send(f'{{"type": "order", "order": "kick-left", "fighter": {literal}}}')
        while (reply := json.loads(ws.recv(timeout=5)))["type"] in ("state", "event"):
            pass
    assert reply["type"] == "error" and reply["reason"].startswith("fighter: ")
    assert literal in reply["reason"]
    assert _rejects(live, "supervisor")["non-finite-number"] >= 1
