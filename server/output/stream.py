"""Fan-out of the stream to WebSocket clients, each with a latest-frame slot.

The tick publishes; it never waits on a client. Each client has one slot for the
newest binary frame (a slow reader skips frames instead of queueing them) and a
bounded queue of text messages (hello, skeleton, events). A client whose text
queue overflows is too slow to keep the protocol's ordering promise (a skeleton
before the frames that use it), so it is dropped rather than left to drift.
"""

from __future__ import annotations

import asyncio
import logging
from collections import deque
from dataclasses import dataclass

logger = logging.getLogger(__name__)

MAX_QUEUED_TEXTS = 256


class TooSlowError(Exception):
    """The client let too many text messages pile up."""


@dataclass
class ClientStats:
    frames_sent: int = 0
    frames_skipped: int = 0
    texts_sent: int = 0


class ClientSlot:
    """What one client has yet to receive: texts in order, then the newest frame."""

    def __init__(self, name: str) -> None:
        self.name = name
        self._frame: bytes | None = None
        self._texts: deque[str] = deque()
        self._wake = asyncio.Event()
        self.overflowed = False
        self.stats = ClientStats()

    def put_frame(self, data: bytes) -> None:
        if self._frame is not None:
            self.stats.frames_skipped += 1
        self._frame = data
        self._wake.set()

    def put_text(self, text: str) -> None:
        if len(self._texts) >= MAX_QUEUED_TEXTS:
            self.overflowed = True
        else:
            self._texts.append(text)
        self._wake.set()

    async def take(self) -> tuple[list[str], bytes | None]:
        """Wait for something to send; returns the texts then the frame (either may be empty)."""
        await self._wake.wait()
        self._wake.clear()
        if self.overflowed:
            raise TooSlowError(f"{self.name}: more than {MAX_QUEUED_TEXTS} messages behind")
        texts = list(self._texts)
        self._texts.clear()
        frame, self._frame = self._frame, None
        self.stats.texts_sent += len(texts)
        self.stats.frames_sent += frame is not None
        return texts, frame


class Broadcaster:
    """The set of connected stream clients."""

    def __init__(self) -> None:
        self.clients: set[ClientSlot] = set()

    def add(self, name: str) -> ClientSlot:
        slot = ClientSlot(name)
        self.clients.add(slot)
        return slot

    def remove(self, slot: ClientSlot) -> None:
        self.clients.discard(slot)

    def publish_frame(self, data: bytes) -> None:
        for slot in self.clients:
            slot.put_frame(data)

    def publish_text(self, text: str) -> None:
        for slot in self.clients:
            slot.put_text(text)
