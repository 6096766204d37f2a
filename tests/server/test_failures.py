"""FailureLog: every failure counted, each kind logged once, then one summary per period."""

from __future__ import annotations

import logging

import pytest

from sparring.server.failures import FailureLog, place


class Clock:
    def __init__(self) -> None:
        self.now_s = 0.0

    def __call__(self) -> float:
        return self.now_s


def _raised(exc: Exception) -> Exception:
    try:
        raise exc
    except Exception as caught:
        return caught


def test_a_repeating_failure_is_logged_once_then_summarised_per_period(
    caplog: pytest.LogCaptureFixture,
) -> None:
    clock = Clock()
    log = FailureLog(logging.getLogger("test.failures"), "tick", period_s=10.0, clock=clock)
    with caplog.at_level(logging.ERROR, logger="test.failures"):
        for k in range(1200):  # 20 s at 60 Hz
            clock.now_s = k / 60
            log.record("fighter 0", _raised(ValueError(f"bad frame {k}")))
    lines = [r for r in caplog.records if r.name == "test.failures"]
    assert len(lines) == 2  # the first, then one summary at 10 s (the next is due at 20 s)
    assert lines[0].exc_info is not None
    first = lines[0].getMessage()
    assert first.startswith("tick failed in fighter 0 (ValueError at test_failures.py:")
    assert lines[1].getMessage().startswith("tick failed in fighter 0 600 more times in 10 s")
    assert "601 in all; last: bad frame 600" in lines[1].getMessage()
    assert log.total == 1200
    assert list(log.counts().values()) == [1200]


def test_kinds_are_told_apart_by_place_type_and_line(caplog: pytest.LogCaptureFixture) -> None:
    log = FailureLog(logging.getLogger("test.failures"), "tick", clock=Clock())
    with caplog.at_level(logging.ERROR, logger="test.failures"):
        for _ in range(3):
            log.record("tick", _raised(ValueError("a")))
            log.record("tick", _raised(KeyError("b")))
            log.record("extra tick", _raised(ValueError("a")))
    assert len(caplog.records) == 3 and log.total == 9
    assert sorted(log.counts().values()) == [3, 3, 3]


def test_place_names_the_innermost_frame() -> None:
    def inner() -> None:
        raise RuntimeError("here")

    try:
        inner()
    except RuntimeError as exc:
        where = place(exc)
    line = inner.__code__.co_firstlineno + 1
    assert where == f"test_failures.py:{line}"
    assert place(RuntimeError("never raised")) == "?"
