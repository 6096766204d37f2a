"""Rate-limited logging: one line per kind per interval, the held-back ones counted."""

from __future__ import annotations

import logging

import pytest

from sparring.server.ratelog import RateLimiter, limit_loggers


class Clock:
    def __init__(self) -> None:
        self.now_s = 0.0

    def __call__(self) -> float:
        return self.now_s


def test_one_per_kind_per_interval_then_the_count_of_the_held_ones() -> None:
    clock = Clock()
    limiter = RateLimiter(10.0, clock)
    assert limiter.admit("emfile") == 0
    assert [limiter.admit("emfile") for _ in range(5)] == [None] * 5
    assert limiter.admit("other") == 0  # kinds are limited apart
    clock.now_s = 9.9
    assert limiter.admit("emfile") is None
    clock.now_s = 10.0
    assert limiter.admit("emfile") == 6
    assert limiter.admit("emfile") is None


def test_a_filtered_logger_writes_each_message_once_per_interval(
    caplog: pytest.LogCaptureFixture,
) -> None:
    clock = Clock()
    limit_loggers(["test.ratelog.noisy"], RateLimiter(60.0, clock))
    limit_loggers(["test.ratelog.noisy"])  # a second call adds no second filter
    noisy = logging.getLogger("test.ratelog.noisy")
    with caplog.at_level(logging.WARNING, logger="test.ratelog.noisy"):
        for i in range(1000):
            noisy.warning("Invalid HTTP request received.")
            noisy.error("accept failed: fd %d\nTraceback ...", i)
        clock.now_s = 61.0
        noisy.warning("Invalid HTTP request received.")
    lines = [r.getMessage() for r in caplog.records]
    assert lines == [
        "Invalid HTTP request received.",
        "accept failed: fd 0\nTraceback ...",
        "Invalid HTTP request received. (999 more like it in the last 60 s)",
    ]
