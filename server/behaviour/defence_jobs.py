"""A database's captured defences, adapted per character where strikes are planned.

Adapting a database's defence clips onto a character (``captured``: 0.2-0.3 s for the
eleven of accad-male2(-more)) would stall the 16 ms tick, so it is a job for the strike
planner's worker (``PlanRequest("defences", character)``), asked once per character
(the fighters' at the start, another on a change of body). ``ready`` hands over each
finished job once; until then the fighter defends with the library's clips. A database
with no defence clips is said once in the log, and the library's clips stay in use; a
job that fails is logged and changes nothing either.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any

from sparring.server.behaviour.captured import CapturedDefence
from sparring.server.behaviour.strike import PlanRequest
from sparring.server.motion.characters import Character

log = logging.getLogger(__name__)
Submit = Callable[[PlanRequest], "Future[Any]"]


class CapturedSource:
    """The captured-defence jobs of one world, by character name."""

    def __init__(self, submit: Submit) -> None:
        self._submit = submit
        self._jobs: dict[str, Future[Any]] = {}
        self._told_none = False

    def ask(self, character: Character) -> None:
        """Start adapting the database's defences onto ``character``, unless asked before."""
        if character.name in self._jobs:
            return
        try:
            self._jobs[character.name] = self._submit(PlanRequest("defences", character))
        except Exception as exc:  # e.g. the planning process is gone: the library defends
            log.error("cannot adapt the database's defences to %s: %s", character.name, exc)

    def ready(self) -> list[tuple[str, tuple[CapturedDefence, ...]]]:
        """The jobs finished since the last call: (character name, its defences)."""
        out = []
        for name, job in list(self._jobs.items()):
            if job is _HANDED or not job.done():
                continue
            self._jobs[name] = _HANDED
            defences = self._result(name, job)
            if defences:
                out.append((name, defences))
        return out

    def _result(self, name: str, job: Future[Any]) -> tuple[CapturedDefence, ...]:
        if job.cancelled() or job.exception() is not None:
            log.error("the database's defences on %s failed: %s", name, job.exception())
            return ()
        defences = tuple(job.result())
        if not defences and not self._told_none:
            self._told_none = True
            log.info("the database has no defence clips: the fighters defend with the built-in")
        elif defences:
            names = ", ".join(d.name for d in defences)
            log.info("%s defends with the database's %d defences: %s", name, len(defences), names)
        return defences


_HANDED: Future[Any] = Future()  # a job already handed over
_HANDED.set_result(())
