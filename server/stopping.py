"""How ``sparring serve`` stops: SIGINT (Ctrl-C) and SIGTERM both end it quietly, exit 0.

While it starts (plain code, before the event loop serves), either signal raises
``KeyboardInterrupt``, which the serve command turns into exit 0. While it serves,
either one asks for a graceful stop: uvicorn closes the connections, the lifespan
stops the edges and the planning process, and the process exits normally, so
multiprocessing's finalizers release the planning queues' semaphores (a process
killed by SIGTERM's default action leaves them to the resource tracker, which warns).

The planning process itself never sees either signal: ``blocked`` holds them off
while it is spawned (a child inherits the signal mask), and it then ignores them; the
parent stops it.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator

SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _interrupt(_sig: int, _frame: object) -> None:
    raise KeyboardInterrupt


def interrupt_on_sigterm() -> None:
    """From now on (main thread) SIGTERM interrupts like Ctrl-C, so start-up stops quietly."""
    signal.signal(signal.SIGTERM, _interrupt)


@contextlib.contextmanager
def on_signals(stop: Callable[[], None]) -> Iterator[None]:
    """Within: SIGINT and SIGTERM call ``stop`` (main thread only; elsewhere nothing changes).

    uvicorn catches both while it serves and, once stopped, raises them again to the
    handlers it found: these, which only call ``stop`` again. Without them Ctrl-C would
    end in a KeyboardInterrupt traceback and SIGTERM in exit 143.
    """
    if threading.current_thread() is not threading.main_thread():
        yield  # an embedded server (tests, benchmarks): its owner stops it
        return
    previous = {sig: signal.signal(sig, lambda _s, _f: stop()) for sig in SIGNALS}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


@contextlib.contextmanager
def blocked() -> Iterator[None]:
    """SIGINT and SIGTERM held off in this thread (and any process it spawns) within."""
    old = signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def ignore() -> None:
    """This process (a planning process) ignores SIGINT and SIGTERM: its parent stops it."""
    for sig in SIGNALS:
        signal.signal(sig, signal.SIG_IGN)
