"""Failures that can repeat every tick: all counted, few logged.

A fault hit 60 times a second must not write 60 tracebacks a second (a broken
database once grew stderr by 90 KB/s and hid everything else). So each kind of
failure (where it happened, the exception's type and the line that raised it) is
logged once with its traceback, then at most once per ``period_s`` as one summary
line while it goes on; the counts are kept for ``/api/health``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

Kind = tuple[str, str, str]  # (where, exception type, file:line that raised)


@dataclass
class _Seen:
    count: int = 0
    since_logged: int = 0
    logged_s: float = 0.0


def place(exc: BaseException) -> str:
    """``file.py:line`` of the innermost frame of ``exc``'s traceback ("?" without one)."""
    tb = exc.__traceback__
    if tb is None:
        return "?"
    while tb.tb_next is not None:
        tb = tb.tb_next
    return f"{Path(tb.tb_frame.f_code.co_filename).name}:{tb.tb_lineno}"


class FailureLog:
    """Counts failures by kind and logs them rate-limited on ``logger``."""

    def __init__(
        self,
        logger: logging.Logger,
        what: str,
        period_s: float = 10.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        """``what`` names the failing activity in log lines ("tick", ...)."""
        self._logger, self._what, self._period_s, self._clock = logger, what, period_s, clock
        self._seen: dict[Kind, _Seen] = {}
        self.total = 0

    def record(self, where: str, exc: BaseException) -> None:
        """Count one failure of ``exc`` in ``where``; log it if its kind is new or due."""
        self.total += 1
        kind = (where, type(exc).__name__, place(exc))
        seen = self._seen.setdefault(kind, _Seen())
        seen.count += 1
        seen.since_logged += 1
        now = self._clock()
        if seen.count == 1:
            self._logger.error(
                "%s failed in %s (%s at %s): %s", self._what, where, kind[1], kind[2], exc,
                exc_info=exc,
            )  # fmt: skip
        elif now - seen.logged_s >= self._period_s:
            self._logger.error(
                "%s failed in %s %d more times in %.0f s (%s at %s), %d in all; last: %s",
                self._what, where, seen.since_logged, now - seen.logged_s, kind[1], kind[2],
                seen.count, exc,
            )  # fmt: skip
        else:
            return
        seen.since_logged, seen.logged_s = 0, now

    def counts(self) -> dict[str, int]:
        """Failures per kind, keyed ``"where: Type at file:line"``."""
        return {f"{w}: {t} at {p}": s.count for (w, t, p), s in self._seen.items()}
