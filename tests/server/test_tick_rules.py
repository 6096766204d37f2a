"""When a tick between deadlines (a plan done, a contact due) stands in for the next
deadline's tick: when it could still be running at that deadline."""

from __future__ import annotations

import pytest

from sparring.server.app import EXTRA_TICK_GUESS_S, WAKE_EARLY_S, stands_in


@pytest.mark.parametrize(
    ("to_deadline_ms", "recent_ms", "expected"),
    [
        (15.0, [3.0, 4.0], False),  # ends 8 ms before the deadline: both ticks run
        (6.5, [3.0, 4.0], True),  # 4 ms of work and the 3 ms wake-up lead: too close
        (6.9, [4.0], True),
        (7.1, [4.0], False),
        (0.5, [], True),
        (1e3 * (WAKE_EARLY_S + EXTRA_TICK_GUESS_S) + 0.1, [], False),  # the guess, before any
        (1e3 * (WAKE_EARLY_S + EXTRA_TICK_GUESS_S) - 0.1, [], True),
        (12.0, [2.0, 9.5, 3.0], True),  # the worst recent one counts
    ],
)
def test_an_extra_tick_near_the_deadline_stands_in_for_it(
    to_deadline_ms: float, recent_ms: list[float], expected: bool
) -> None:
    assert stands_in(to_deadline_ms / 1e3, [r / 1e3 for r in recent_ms]) is expected
