"""Logging that cannot flood: each kind of repeated failure at most once per interval.

An edge that fails on every attempt (``accept`` out of file descriptors, a peer sending
garbage a thousand times a second) would otherwise write a line, often a traceback, per
attempt: 91 MB of stderr in 20 s in issue 14, which costs more than the failure itself.
The first line of a kind is written; the next ones within ``interval_s`` are only
counted, and their number is added to the next line of that kind that gets through.

``RateLimiter`` is for our own log calls; ``RateLimitFilter`` is for loggers whose
messages we do not write (uvicorn's, asyncio's), keyed on each message's first line.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterable

INTERVAL_S = 60.0
_KEY_CHARS = 120  # enough of a first line to tell kinds apart, not enough to hold an address


class RateLimiter:
    """Admits one event per kind per ``interval_s`` and counts the ones it holds back."""

    def __init__(
        self, interval_s: float = INTERVAL_S, clock: Callable[[], float] = time.monotonic
    ) -> None:
        self.interval_s = interval_s
        self.clock = clock
        self._last_s: dict[str, float] = {}
        self._held: dict[str, int] = {}

    def admit(self, kind: str) -> int | None:
        """None: hold this one back; else how many of its kind were held back before it."""
        now = self.clock()
        last = self._last_s.get(kind)
        if last is not None and now - last < self.interval_s:
            self._held[kind] = self._held.get(kind, 0) + 1
            return None
        self._last_s[kind] = now
        return self._held.pop(kind, 0)

    def log(self, logger: logging.Logger, level: int, kind: str, msg: str, *args: object) -> None:
        """``logger.log(level, msg, *args)`` unless one of ``kind`` went out recently."""
        held = self.admit(kind)
        if held is not None:
            logger.log(level, msg + _held_note(held, self.interval_s), *args)


def _held_note(held: int, interval_s: float) -> str:
    return f" ({held} more like it in the last {interval_s:g} s)" if held else ""


class RateLimitFilter(logging.Filter):
    """A logger filter: records with the same logger and first line pass once per interval."""

    def __init__(self, limiter: RateLimiter | None = None) -> None:
        super().__init__()
        self.limiter = limiter or RateLimiter()

    def filter(self, record: logging.LogRecord) -> bool:
        first_line = str(record.msg).partition("\n")[0][:_KEY_CHARS]
        held = self.limiter.admit(f"{record.name}: {first_line}")
        if held is None:
            return False
        if held:
            record.msg = str(record.msg) + _held_note(held, self.limiter.interval_s)
        return True


def limit_loggers(names: Iterable[str], limiter: RateLimiter | None = None) -> None:
    """Put one ``RateLimitFilter`` on each named logger (again: no second filter)."""
    for name in names:
        target = logging.getLogger(name)
        if not any(isinstance(f, RateLimitFilter) for f in target.filters):
            target.addFilter(RateLimitFilter(limiter))
