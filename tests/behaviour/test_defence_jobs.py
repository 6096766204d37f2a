"""The captured-defence jobs of a world (``defence_jobs.CapturedSource``): a database with
no defence clips leaves the built-in defences in use, and says so once."""

from __future__ import annotations

import logging
from concurrent.futures import Future
from typing import Any

import pytest

from sparring.server.behaviour.defence_jobs import CapturedSource
from sparring.server.behaviour.strike import PlanRequest
from sparring.server.motion import characters


def _done(result: Any) -> Future[Any]:
    f: Future[Any] = Future()
    f.set_result(result)
    return f


def test_a_database_without_defences_hands_nothing_over_and_logs_once(
    caplog: pytest.LogCaptureFixture,
) -> None:
    asked: list[PlanRequest] = []

    def submit(r: PlanRequest) -> Future[Any]:
        asked.append(r)
        return _done(())

    source = CapturedSource(submit)
    chars = characters.library()
    with caplog.at_level(logging.INFO):
        for name in ("master", "kid", "master"):
            source.ask(chars[name])
        assert source.ready() == [] and source.ready() == []
    assert [r.kind for r in asked] == ["defences", "defences"]  # once per character
    told = [r for r in caplog.records if "no defence clips" in r.getMessage()]
    assert len(told) == 1


def test_a_failed_job_is_logged_and_changes_nothing(caplog: pytest.LogCaptureFixture) -> None:
    failed: Future[Any] = Future()
    failed.set_exception(RuntimeError("no capture"))
    source = CapturedSource(lambda _r: failed)
    with caplog.at_level(logging.ERROR):
        source.ask(characters.library()["giant"])
        assert source.ready() == []
    assert any("no capture" in r.getMessage() for r in caplog.records)
