from __future__ import annotations

import asyncio

import pytest

from sparring.server.output.stream import MAX_QUEUED_TEXTS, Broadcaster, TooSlowError


def test_a_slow_client_skips_frames_and_keeps_texts_in_order() -> None:
    async def go() -> None:
        b = Broadcaster()
        slot = b.add("slow")
        b.publish_text("hello")
        for i in range(100):
            b.publish_frame(bytes([i]))
        b.publish_text("event")
        texts, frame = await slot.take()
        assert texts == ["hello", "event"]
        assert frame == bytes([99])  # only the newest frame is kept
        assert slot.stats.frames_skipped == 99

    asyncio.run(go())


def test_a_client_too_far_behind_on_texts_is_dropped() -> None:
    async def go() -> None:
        b = Broadcaster()
        slot = b.add("stuck")
        for i in range(MAX_QUEUED_TEXTS + 1):
            b.publish_text(str(i))
        with pytest.raises(TooSlowError):
            await slot.take()

    asyncio.run(go())
