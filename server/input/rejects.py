"""RejectCounter: how much bad input each edge has dropped, and why.

Every edge increments it instead of raising or logging loudly, so a flood of garbage costs a
dict update per packet and shows up in the server's stats rather than in tracebacks.
"""

from __future__ import annotations

import threading
from collections import Counter

# Distinct (source, reason) pairs kept; beyond that counts fold into (source, "other") so a
# hostile sender cannot grow the table. Edges use fixed source names, so this rarely matters.
MAX_KEYS = 512


class RejectCounter:
    """Counts rejected inputs per source (edge name, e.g. "osc") and per reason.

    A lock makes increments safe even if an edge ever runs in a helper thread; in the asyncio
    loop it is uncontended and costs well under a microsecond.
    """

    def __init__(self) -> None:
        self._counts: Counter[tuple[str, str]] = Counter()
        self._lock = threading.Lock()

    def reject(self, source: str, reason: str, n: int = 1) -> None:
        """Record n rejected inputs from source for reason."""
        key = (source, reason)
        with self._lock:
            if key not in self._counts and len(self._counts) >= MAX_KEYS:
                key = (source, "other")
            self._counts[key] += n

    def count(self, source: str | None = None, reason: str | None = None) -> int:
        """Total rejects matching source and reason (None matches anything)."""
        with self._lock:
            return sum(
                n
                for (s, r), n in self._counts.items()
                if (source is None or s == source) and (reason is None or r == reason)
            )

    def snapshot(self) -> dict[str, dict[str, int]]:
        """A copy of the counts as {source: {reason: n}}."""
        out: dict[str, dict[str, int]] = {}
        with self._lock:
            for (source, reason), n in self._counts.items():
                out.setdefault(source, {})[reason] = n
        return out

    def total(self) -> int:
        """All rejects from every source."""
        with self._lock:
            return sum(self._counts.values())
