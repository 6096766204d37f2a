"""The served bodies: each character's ``.glb``, built once and kept.

Building takes about a second of numpy per character, most of it holding the interpreter
lock: in a thread of the server it made the tick late by milliseconds for as long as it
ran. So a body is built where the strike planner runs (``PlanningWorker.call``: a
process of its own, after the planner's warm-up), every character's as the server
starts (``warm``), so the viewer's first request usually finds it ready; a request for a
body not yet built waits for it (the route is a plain function: FastAPI runs it in its
thread pool). A character is known by its object, so a reloaded character with the same
name gets a new body.
"""

from __future__ import annotations

import functools
import logging
import threading
import time
from collections.abc import Callable, Iterable
from concurrent.futures import Future

from sparring.server.body.build import LOD_STEPS_M, build
from sparring.server.motion.characters import Character
from sparring.server.output.gltf import glb

logger = logging.getLogger(__name__)
Built = tuple[bytes, float]  # the .glb and the seconds its build took
Build = Callable[[Character, int], Built]
Submit = Callable[[Build, Character, int], "Future[Built]"]
LODS = tuple(range(len(LOD_STEPS_M)))


def body_glb(character: Character, lod: int = 0) -> Built:
    """The character's body at a level of detail as binary glTF, and its build's seconds."""
    t0 = time.perf_counter()
    data = glb(build(character, lod=lod))
    return data, time.perf_counter() - t0


def _here(fn: Build, c: Character, lod: int) -> Future[Built]:
    future: Future[Built] = Future()
    try:
        future.set_result(fn(c, lod))
    except Exception as exc:  # the route answers 500 for this body only
        future.set_exception(exc)
    return future


class BodyCache:
    """``submit(body_glb, character)`` runs a build somewhere (default: here, now)."""

    def __init__(self, submit: Submit | None = None) -> None:
        self._submit: Submit = submit or _here
        self._lock = threading.Lock()
        self._builds: dict[tuple[str, int], tuple[Character, Future[Built]]] = {}

    def _build(self, character: Character, lod: int) -> Future[Built]:
        with self._lock:
            kept = self._builds.get((character.name, lod))
            if kept is not None and kept[0] is character:
                return kept[1]
            future = self._submit(body_glb, character, lod)
            self._builds[character.name, lod] = (character, future)
        future.add_done_callback(functools.partial(_logged, f"{character.name} (lod {lod})"))
        return future

    def glb(self, character: Character, lod: int = 0, timeout_s: float = 60.0) -> bytes:
        """The character's body as binary glTF (waiting for its build if need be)."""
        return self._build(character, lod).result(timeout_s)[0]

    def ready(self) -> bool:
        """Whether every body asked for so far is built (or failed)."""
        with self._lock:
            return all(f.done() for _, f in self._builds.values())

    def warm(self, characters: Iterable[Character]) -> None:
        """Start building every character's body; failures are logged, not raised."""
        todo = list(characters)
        for lod in LODS:
            for c in todo:
                self._build(c, lod)


def _logged(name: str, future: Future[Built]) -> None:
    if future.cancelled():
        return
    exc = future.exception()
    if exc is not None:
        logger.error("could not build the body of %s: %s", name, exc)
    else:
        data, took_s = future.result()
        logger.info("body of %s: %d bytes in %.2f s", name, len(data), took_s)
