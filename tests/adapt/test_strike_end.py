"""A strike plays its clip up to its recovery, not the rest of a take of several strikes."""

from __future__ import annotations

from sparring.server.adapt import pipeline

DT = 1 / 30


def test_a_long_take_ends_after_the_recovery() -> None:
    # Bandai's punch takes: a contact at frame 163 of 284 (5 s of combinations after it).
    end = pipeline.strike_end(284, 134, 163, DT)
    assert end == 163 + max(round(pipeline.RECOVERY_MIN_S / DT), 2 * 29) + 1 < 284


def test_a_short_clip_plays_to_its_end() -> None:
    # The built-in punches: guard to contact in 6 frames, 21 frames in all.
    assert pipeline.strike_end(22, 0, 6, DT) == 22


def test_the_recovery_is_at_least_twice_the_approach() -> None:
    assert pipeline.strike_end(400, 0, 30, DT) == 30 + 60 + 1
