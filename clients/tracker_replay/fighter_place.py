"""Where the fighter's head is: read from the server's ``GET /api/state`` every 0.2 s.

The state gives each fighter's ``head_m`` (the Head joint of the pose it shows, world m);
from a server older than that, the head is guessed from ``root_m`` and ``height_m``. The
first fighter listed is the one aimed at. Until a state has been read, the head is a fixed
place (``fallback_m``); when the server stops answering, the last place read stays. Either
way the first failure is logged once as a warning, so a replay without a server runs on.
"""

from __future__ import annotations

import asyncio
import json
import logging
import urllib.request
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

logger = logging.getLogger(__name__)

POLL_S = 0.2
TIMEOUT_S = 0.5
#: The Head joint's height in the guard, as a fraction of the character's height: 0.79-0.84
#: over the built-in characters (the guard crouches), for servers that give no head_m.
GUARD_HEAD_H = 0.83
#: Where a fighter's head ends up with the attacker at its default place (0, -0.4): placed 2 m
#: away towards the room's centre, the fighter steps into its striking band (0.36-0.58 of its
#: height: about 0.8 m for the master), its head low in the guard.
DEFAULT_FIGHTER_AT = (0.0, 1.45, 0.4)


def _vector(value: object) -> NDArray[np.float64] | None:
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    return v if v.shape == (3,) and np.all(np.isfinite(v)) else None


def head_from_state(state: Mapping[str, Any]) -> NDArray[np.float64] | None:
    """``(3,)`` the first fighter's head (world m) from a ``/api/state`` document, or None
    if it holds no usable fighter."""
    fighters = state.get("fighters")
    if not isinstance(fighters, list) or not fighters or not isinstance(fighters[0], dict):
        return None
    fighter = fighters[0]
    if fighter.get("head_m") is not None:
        return _vector(fighter["head_m"])
    root, height = _vector(fighter.get("root_m")), fighter.get("height_m")
    if root is None or not isinstance(height, int | float):
        return None
    return root + np.array([0.0, GUARD_HEAD_H * float(height), 0.0])


def get_state(base_url: str, timeout_s: float = TIMEOUT_S) -> dict[str, Any]:
    """``GET base_url/api/state`` as a dict (blocking); OSError or ValueError if it fails."""
    # Straight to the server: an http_proxy set for the outside world must not carry it.
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    with opener.open(base_url.rstrip("/") + "/api/state", timeout=timeout_s) as r:
        doc = json.loads(r.read())
    if not isinstance(doc, dict):
        raise ValueError("the state is not a JSON object")
    return doc


class FighterPlace:
    """The fighter's head as last read (``head_m``, ``(3,)`` world m); ``live`` once read.

    ``base_url`` None never asks a server: the head stays at ``fallback_m``.
    """

    def __init__(self, base_url: str | None, fallback_m: ArrayLike = DEFAULT_FIGHTER_AT) -> None:
        self.base_url = base_url
        self.head_m = np.array(fallback_m, dtype=np.float64)
        self.live = False
        self._warned = False

    async def poll_once(self) -> bool:
        """Read the state once; True if it gave the head."""
        if self.base_url is None:
            return False
        try:
            head = head_from_state(await asyncio.to_thread(get_state, self.base_url))
        except (OSError, ValueError) as exc:
            self._warn(f"cannot read {self.base_url}/api/state ({exc})")
            return False
        if head is None:
            self._warn(f"{self.base_url}/api/state has no fighter to aim at")
            return False
        self.head_m, self.live = head, True
        return True

    async def run(self, poll_s: float = POLL_S) -> None:
        """Poll every ``poll_s`` until cancelled."""
        while True:
            await self.poll_once()
            await asyncio.sleep(poll_s)

    def _warn(self, what: str) -> None:
        if not self._warned:
            self._warned = True
            where = "the last place read" if self.live else f"{self.head_m.tolist()}"
            logger.warning("%s: aiming at %s", what, where)
