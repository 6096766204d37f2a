"""The web edge's rules on their own: token checks, origins, exposure, the rate bucket."""

from __future__ import annotations

import pytest

from sparring.server.output.limits import TokenBucket
from sparring.server.output.security import bearer_ok, cross_origin, token_matches


@pytest.mark.parametrize(
    ("header", "ok"),
    [
        ("Bearer s3cret", True),
        ("bearer s3cret", True),
        ("BEARER  s3cret ", True),
        ("Bearer s3cre", False),
        ("Bearer s3cret2", False),
        ("Basic s3cret", False),
        ("s3cret", False),
        ("Bearer", False),
        ("", False),
        (None, False),
    ],
)
def test_bearer(header: str | None, ok: bool) -> None:
    assert bearer_ok("s3cret", header) is ok


@pytest.mark.parametrize("given", [None, 7, ["s3cret"], b"s3cret", "", "S3CRET"])
def test_only_the_exact_token_string_matches(given: object) -> None:
    assert token_matches("s3cret", given) is False
    assert token_matches("s3cret", "s3cret") is True


def _scope(origin: str | None, host: str = "127.0.0.1:8000", scheme: str = "http") -> dict:
    headers = [(b"host", host.encode())]
    if origin is not None:
        headers.append((b"origin", origin.encode()))
    return {"type": "http", "scheme": scheme, "headers": headers}


@pytest.mark.parametrize(
    ("origin", "foreign"),
    [
        (None, False),
        ("http://127.0.0.1:8000", False),
        ("HTTP://127.0.0.1:8000", False),
        ("http://127.0.0.1:8001", True),
        ("http://localhost:8000", True),
        ("https://127.0.0.1:8000", True),
        ("null", True),
        ("http://127.0.0.1:8000.evil.example", True),
    ],
)
def test_cross_origin(origin: str | None, foreign: bool) -> None:
    assert (cross_origin(_scope(origin)) is not None) is foreign


def test_websocket_scopes_compare_with_http_origins() -> None:
    assert cross_origin(_scope("http://h:1", "h:1", "ws")) is None
    assert cross_origin(_scope("https://h:1", "h:1", "wss")) is None
    assert cross_origin(_scope("http://h:1", "h:1", "wss")) is not None


def test_token_bucket_allows_bursts_then_the_rate() -> None:
    now = [0.0]
    bucket = TokenBucket(10.0, 5, clock=lambda: now[0])
    assert [bucket.allow() for _ in range(7)] == [True] * 5 + [False] * 2
    now[0] += 0.1  # one token back
    assert [bucket.allow() for _ in range(2)] == [True, False]
    now[0] += 100.0  # never more than the burst
    assert sum(bucket.allow() for _ in range(10)) == 5
    with pytest.raises(ValueError):
        TokenBucket(0.0, 1)
