"""The query's matrix products run on the calling thread.

A query's BLAS calls are small (``n x 39`` by ``39 x 3``). OpenBLAS's helper threads
then cost more than they save: they wake for each call and spin after it, and on
the 2-core machine shared with the tick, the web server and the trackers they took
the 1000x library's p50 from 3 ms to 9 ms (measured with ``OPENBLAS_NUM_THREADS``
1 vs 2). So each query limits BLAS to one thread while it runs (``threadpoolctl``,
which scikit-learn already depends on; about 5 us to set and restore).

The limit is process-wide, so it is reference-counted under a lock: the first query
in sets it, the last one out restores the original count, and concurrent queries
never leave it changed. Other code's BLAS calls made while a query runs are
single-threaded for that long (a few milliseconds).
"""

from __future__ import annotations

import threading
from functools import cache
from types import TracebackType
from typing import Any

from threadpoolctl import ThreadpoolController  # type: ignore[import-untyped]


@cache
def _controller() -> ThreadpoolController:
    return ThreadpoolController()  # scans the loaded libraries: once


def warm() -> None:
    """Find the BLAS libraries now (a few ms) rather than in the first query."""
    _controller()


class _OneBlasThread:
    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._depth = 0
        self._limiter: Any = None

    def __enter__(self) -> None:
        with self._lock:
            if self._depth == 0:
                self._limiter = _controller().limit(limits=1, user_api="blas")
            self._depth += 1

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        with self._lock:
            self._depth -= 1
            if self._depth == 0:
                self._limiter.restore_original_limits()
                self._limiter = None


#: ``with one_blas_thread: ...`` around a query.
one_blas_thread = _OneBlasThread()
