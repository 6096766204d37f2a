"""The served bodies: each character's ``.glb``, built once and kept.

Building takes a fraction of a second of numpy, so it runs off the event loop: in FastAPI's
thread pool (the route is a plain function), and for every character in a thread started
with the server (``warm_in_background``), so the viewer's first request finds it ready. A
lock keeps a request and the warm-up from building the same body twice. A character is
known by its object, so a reloaded character with the same name gets a new body.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Iterable

from sparring.server.body.build import build
from sparring.server.motion.characters import Character
from sparring.server.output.gltf import glb

logger = logging.getLogger(__name__)


class BodyCache:
    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._files: dict[str, tuple[Character, bytes]] = {}

    def glb(self, character: Character) -> bytes:
        """The character's body as binary glTF (built now if it is the first time)."""
        with self._lock:
            kept = self._files.get(character.name)
            if kept is not None and kept[0] is character:
                return kept[1]
            t0 = time.perf_counter()
            data = glb(build(character))
            logger.info("body of %s: %d bytes in %.2f s", character.name, len(data),
                        time.perf_counter() - t0)  # fmt: skip
            self._files[character.name] = (character, data)
            return data

    def warm_in_background(self, characters: Iterable[Character]) -> threading.Thread:
        """Build every character's body in a daemon thread; failures are logged, not raised."""
        todo = list(characters)

        def warm() -> None:
            for c in todo:
                try:
                    self.glb(c)
                except Exception:  # a body that cannot be built is a 500 for its route only
                    logger.exception("could not build the body of %s", c.name)

        thread = threading.Thread(target=warm, name="bodies", daemon=True)
        thread.start()
        return thread
