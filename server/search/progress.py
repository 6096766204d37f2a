"""Progress of a database build: bars on a terminal, nothing anywhere else.

A bar redraws itself with carriage returns, which a file or a CI log keeps as
hundreds of updates; so the bars (tqdm, on stderr: stdout stays clean for the JSON
summary) are shown only when stderr is a terminal, and the command's one summary
line is all a log gets.
"""

from __future__ import annotations

import sys
from types import TracebackType
from typing import TextIO

from tqdm import tqdm

_STEPS = 100
_FORMAT = "{desc} {percentage:3.0f}%|{bar}| {elapsed}"  # a stage's share, not items per second


class Bars:
    """A ``Progress`` callback (``stage``, fraction done) drawing one bar per stage."""

    def __init__(self, stream: TextIO | None = None) -> None:
        self._stream = sys.stderr if stream is None else stream
        isatty = getattr(self._stream, "isatty", None)
        self.shown = bool(isatty and isatty())
        self._bar: tqdm | None = None
        self._stage = ""

    def __call__(self, stage: str, fraction: float) -> None:
        if not self.shown:
            return
        if stage != self._stage or self._bar is None:
            self._finish()
            self._stage = stage
            self._bar = tqdm(
                total=_STEPS, desc=f"{stage:>8}", file=self._stream, bar_format=_FORMAT
            )
        self._bar.update(min(_STEPS, round(_STEPS * fraction)) - self._bar.n)

    def _finish(self, done: bool = True) -> None:
        """Close the current bar, full if its stage is over (a stage reports sparsely)."""
        if self._bar is not None:
            if done:
                self._bar.update(_STEPS - self._bar.n)
            self._bar.close()
            self._bar = None

    def __enter__(self) -> Bars:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._finish(done=kind is None)
