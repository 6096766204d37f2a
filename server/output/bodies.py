"""The served bodies: each character's ``.glb``, built on first request and kept.

Building takes about a second of numpy, so it runs in FastAPI's thread pool (the route is
a plain function) and once per character: a lock keeps two first requests from building
the same body twice. A character is known by its object, so a reloaded character with the
same name gets a new body.
"""

from __future__ import annotations

import logging
import threading
import time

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
