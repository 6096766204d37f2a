"""HTTP bad input on a real server: answered with a reason, counted under "http", tick unharmed."""

from __future__ import annotations

import asyncio
import socket
from collections.abc import Iterator

import httpx
import pytest

from sparring.bench.live import Live, running
from tests.security.rawhttp import exchange, read_response, status

AUTH = {"Authorization": "Bearer test-token"}
JSON = {"Content-Type": "application/json"}


@pytest.fixture(scope="module")
def live() -> Iterator[Live]:
    with running(max_body_bytes=4096) as server:
        yield server


def _base(live: Live) -> str:
    return f"http://127.0.0.1:{live.http_port}"


def _http_rejects(live: Live) -> dict[str, int]:
    health = httpx.get(f"{_base(live)}/api/health").json()
    rejected: dict[str, int] = health["rejected"].get("http", {})
    return rejected


def _post(live: Live, path: str, content: bytes, headers: dict[str, str] | None = None) -> bytes:
    head = {"Host": f"127.0.0.1:{live.http_port}", "Content-Type": "application/json", **AUTH}
    head.update(headers or {})
    head.setdefault("Content-Length", str(len(content)))
    lines = "".join(f"{k}: {v}\r\n" for k, v in head.items())
    return exchange(live.http_port, f"POST {path} HTTP/1.1\r\n{lines}\r\n".encode() + content)


@pytest.mark.parametrize(
    ("body", "reason"),
    [
        (b"{", "invalid-json"),
        (b'{"order": "punch-left"', "invalid-json"),
        (b"\xff\xfe", "invalid-json"),
        (b'{"order": "headbutt"}', "invalid-input"),
        (b'{"order": 7}', "invalid-input"),
        (b'["punch-left"]', "invalid-input"),
        (b'{"order": "kick-left", "fighter": -1}', "invalid-input"),
        (b'{"order": "kick-left", "fighter": "0"}', "invalid-input"),
        (b'{"order": "kick-left", "fighter": true}', "invalid-input"),
        (b"", "invalid-input"),
    ],
)
def test_bad_order_bodies_are_422_and_counted(live: Live, body: bytes, reason: str) -> None:
    before = _http_rejects(live).get(reason, 0)
    response = _post(live, "/api/orders", body)
    assert status(response) == 422
    assert b"detail" in response
    assert _http_rejects(live)[reason] == before + 1


@pytest.mark.parametrize(
    ("path", "body"),
    [
        ("/api/autonomy", b'{"on": "TRUE"}'),
        ("/api/autonomy", b'{"on": "true"}'),
        ("/api/autonomy", b'{"on": 1}'),
        ("/api/autonomy", b'{"on": "on"}'),
        ("/api/character", b'{"name": 7}'),
        ("/api/character", b'{"name": "kid", "fighter": "0"}'),
    ],
)
def test_bodies_are_read_as_written_not_coerced(live: Live, path: str, body: bytes) -> None:
    before = _http_rejects(live).get("invalid-input", 0)
    assert status(_post(live, path, body)) == 422
    assert _http_rejects(live)["invalid-input"] == before + 1


def test_unknown_character_and_fighter_are_refused_with_a_reason(live: Live) -> None:
    base = _base(live)
    before = _http_rejects(live)
    r = httpx.post(f"{base}/api/character", json={"name": "godzilla"}, headers=AUTH)
    assert r.status_code == 409 and "unknown character" in r.json()["reason"]
    r = httpx.post(f"{base}/api/character", json={"name": "kid", "fighter": 9}, headers=AUTH)
    assert r.status_code == 409 and r.json()["reason"] == "no fighter 9"
    after = _http_rejects(live)
    assert after["unknown-character"] == before.get("unknown-character", 0) + 1
    assert after["unknown-fighter"] == before.get("unknown-fighter", 0) + 1
    assert httpx.get(f"{base}/api/state").json()["fighters"][0]["character"] == "master"


def test_a_declared_oversized_body_is_answered_413_before_it_is_sent(live: Live) -> None:
    before = _http_rejects(live).get("body-too-large", 0)
    with socket.create_connection(("127.0.0.1", live.http_port), timeout=5) as s:
        s.sendall(
            f"POST /api/orders HTTP/1.1\r\nHost: [::1]\r\nAuthorization: Bearer test-token\r\n"
            f"Content-Type: application/json\r\nContent-Length: {10**9}\r\n\r\n".encode()
        )
        response = read_response(s)  # not one byte of the body was sent
    assert status(response) == 413 and b"4096 bytes" in response
    assert _http_rejects(live)["body-too-large"] == before + 1


def test_a_chunked_body_over_the_limit_is_cut_off_with_413(live: Live) -> None:
    before = _http_rejects(live).get("body-too-large", 0)
    chunk = b"1000\r\n" + b" " * 0x1000 + b"\r\n"
    with socket.create_connection(("127.0.0.1", live.http_port), timeout=5) as s:
        s.sendall(
            b"POST /api/character HTTP/1.1\r\nHost: [::1]\r\nAuthorization: Bearer test-token\r\n"
            b"Content-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n" + chunk * 3
        )
        response = read_response(s)
    assert status(response) == 413
    assert _http_rejects(live)["body-too-large"] == before + 1


def test_a_body_just_under_the_limit_is_parsed(live: Live) -> None:
    body = b'{"order": "kick-left"}'
    padded = body[:-1] + b" " * (4096 - len(body)) + b"}"
    assert len(padded) == 4096
    response = _post(live, "/api/orders", padded)
    assert status(response) in (202, 409)  # answered by the world, not by the limit
    assert b'"reason"' in response


@pytest.mark.parametrize(
    ("headers", "code", "reason"),
    [
        ({"Authorization": "Bearer wrong"}, 401, "unauthorized"),
        ({"Authorization": "Basic dGVzdC10b2tlbg=="}, 401, "unauthorized"),
    ],
)
def test_bad_headers_are_refused_and_counted(
    live: Live, headers: dict[str, str], code: int, reason: str
) -> None:
    before = _http_rejects(live).get(reason, 0)
    response = _post(live, "/api/orders", b'{"order": "kick-left"}', headers)
    assert status(response) == code
    assert _http_rejects(live)[reason] == before + 1


def test_a_malformed_content_length_is_refused_by_the_http_parser(live: Live) -> None:
    # h11 refuses it before the app sees it (so it is not counted, and uvicorn logs it).
    response = _post(live, "/api/orders", b'{"order": "kick-left"}', {"Content-Length": "12x"})
    assert status(response) == 400


def test_unknown_paths_and_methods_are_counted(live: Live) -> None:
    base = _base(live)
    before = _http_rejects(live)
    assert httpx.get(f"{base}/api/nothing").status_code == 404
    assert httpx.delete(f"{base}/api/orders").status_code == 405
    assert httpx.get(f"{base}/api/health", params={"window_s": "-1"}).status_code == 422
    after = _http_rejects(live)
    assert after["not-found"] == before.get("not-found", 0) + 1
    assert after["method-not-allowed"] == before.get("method-not-allowed", 0) + 1
    assert after["invalid-input"] == before.get("invalid-input", 0) + 1


def test_a_flood_of_bad_requests_leaves_the_tick_running_and_orders_answered(live: Live) -> None:
    base = _base(live)
    n_bad, workers = 1500, 16

    async def flood() -> list[httpx.Response]:
        async def bad(worker: int) -> set[int]:
            async with httpx.AsyncClient(base_url=base, headers=AUTH, timeout=30) as http:
                codes = set()
                for k in range(worker, n_bad, workers):
                    r = await http.post("/api/orders", content=b"{" * (k % 50 + 1), headers=JSON)
                    codes.add(r.status_code)
                return codes

        async def good() -> list[httpx.Response]:
            out = []
            async with httpx.AsyncClient(base_url=base, headers=AUTH, timeout=30) as http:
                for k in range(10):
                    order = ("punch-left", "kick-right")[k % 2]
                    out.append(await http.post("/api/orders", json={"order": order}))
                    await asyncio.sleep(0.05)
            return out

        *codes, answers = await asyncio.gather(*(bad(w) for w in range(workers)), good())
        assert set().union(*codes) == {422}
        return answers

    before = httpx.get(f"{base}/api/health").json()
    answers = asyncio.run(flood())
    after = httpx.get(f"{base}/api/health", params={"window_s": 5}).json()
    for r in answers:  # every good order answered: accepted, or refused with a reason
        assert r.status_code in (202, 409)
        assert r.json()["accepted"] or r.json()["reason"]
    assert after["rejected"]["http"]["invalid-json"] >= n_bad
    # The tick went on: sanity bounds only (a whole tick period, not a performance target).
    assert after["ticks"] > before["ticks"]
    assert after["tick_late_p50_ms"] < 1e3 / after["rate_hz"]
