"""sparring.protocol.client against tiny real websockets servers on free loopback ports."""

from __future__ import annotations

import asyncio
import logging
import queue
import threading
import time
from collections.abc import AsyncIterator, Awaitable, Callable, Coroutine
from typing import Any

import numpy as np
import pytest
from websockets.asyncio.server import Server, ServerConnection, serve

from sparring.protocol import messages as msg
from sparring.protocol.client import Disconnected, StreamClient, StreamMessage
from sparring.protocol.frame import FighterFrame, FighterState, Frame, encode_frame

Handler = Callable[[ServerConnection], Awaitable[None]]


def skeleton(joints: int) -> msg.Skeleton:
    names = tuple(f"J{i}" for i in range(joints))
    return msg.Skeleton(names, np.arange(-1, joints - 1), np.zeros((joints, 3)), {})


def hello(joints: int = 3, version: int = 1) -> str:
    text = msg.hello_json(60.0, [msg.Fighter(0, "default", 0, skeleton(joints))])
    return text.replace('"protocol": 1', f'"protocol": {version}')


def frame(frame_id: int, joints: int = 3, generation: int = 0) -> bytes:
    rotations = np.tile([0.0, 0.0, 0.0, 1.0], (joints, 1))
    fighter = FighterFrame(0, FighterState.GUARD, generation, np.zeros(3), rotations)
    return encode_frame(Frame(frame_id, frame_id / 60.0, fighters=(fighter,)))


def streaming(base: int, count: int, connections: list[str]) -> Handler:
    """A server handler: hello, `count` frames from id `base`, then stay open."""
    async def handler(ws: ServerConnection) -> None:
        connections.append(ws.request.path if ws.request else "?")
        await ws.send(hello())
        for i in range(count):
            await ws.send(frame(base + i))
        await ws.wait_closed()
    return handler


def sending(*items: str | bytes) -> Handler:
    async def handler(ws: ServerConnection) -> None:
        for item in items:
            await ws.send(item)
        await ws.wait_closed()
    return handler


async def start(handler: Handler, port: int = 0) -> tuple[Server, int]:
    server = await serve(handler, "127.0.0.1", port)
    return server, int(next(iter(server.sockets)).getsockname()[1])


async def take(it: AsyncIterator[StreamMessage], n: int) -> list[StreamMessage]:
    return [await anext(it) for _ in range(n)]


def run(coro: Coroutine[Any, Any, None]) -> None:
    # A generous bound so a broken client fails the test instead of hanging it.
    asyncio.run(asyncio.wait_for(coro, timeout=30))


def frame_ids(items: list[StreamMessage]) -> list[int]:
    return [m.frame_id for m in items if isinstance(m, Frame)]


def test_receives_hello_then_frames_and_reconnects_after_a_restart() -> None:
    async def scenario() -> None:
        connections: list[str] = []
        server, port = await start(streaming(0, 3, connections))
        async with StreamClient("127.0.0.1", port, initial_backoff_s=0.02,
                                max_backoff_s=0.1) as client:
            it = client.messages()
            first = await take(it, 4)
            assert isinstance(first[0], msg.Hello) and first[0].fighters[0].character == "default"
            assert frame_ids(first) == [0, 1, 2]
            assert client.connected and client.latest_frame is not None
            assert client.latest_frame.frame_id == 2
            server.close()
            await server.wait_closed()
            gone = await anext(it)
            assert isinstance(gone, Disconnected) and not client.connected
            server, _ = await start(streaming(100, 2, connections), port)  # same port, new server
            second = await take(it, 3)
            assert isinstance(second[0], msg.Hello)
            assert frame_ids(second) == [100, 101]
            assert client.connected and client.latest_frame.frame_id == 101
        server.close()
        await server.wait_closed()
        assert connections == ["/ws/stream", "/ws/stream"]
    run(scenario())


def test_another_protocol_version_is_fatal_and_not_retried() -> None:
    async def scenario() -> None:
        connections: list[str] = []

        async def handler(ws: ServerConnection) -> None:
            connections.append("x")
            await ws.send(hello(version=2))
            await ws.wait_closed()
        server, port = await start(handler)
        client = StreamClient("127.0.0.1", port, initial_backoff_s=0.01)
        task = client.start()
        with pytest.raises(msg.UnsupportedVersionError, match="version 2"):
            await take(client.messages(), 1)
        assert task.done() and isinstance(task.exception(), msg.UnsupportedVersionError)
        assert connections == ["x"] and not client.connected
        await client.close()
        server.close()
        await server.wait_closed()
    run(scenario())


def test_bad_and_inconsistent_messages_are_dropped_not_fatal(
        caplog: pytest.LogCaptureFixture) -> None:
    new_fighter = msg.Fighter(0, "tall", 1, skeleton(5))

    async def scenario() -> None:
        server, port = await start(sending(
            frame(0),  # before the hello: dropped
            hello(), b"garbage", '{"type": "pose"}',
            frame(1, joints=2),  # generation 0 has 3 joints: dropped
            frame(2), msg.skeleton_json(new_fighter), frame(3, joints=5, generation=1)))
        async with StreamClient("127.0.0.1", port) as client:
            got = await take(client.messages(), 4)
            assert isinstance(got[0], msg.Hello)
            assert isinstance(got[2], msg.SkeletonChange)
            assert frame_ids(got) == [2, 3]
            assert client.fighters[0].generation == 1
            current = client.skeleton_for(0, 1)
            assert current is not None and current.joint_count == 5
            assert client.skeleton_for(0, 0) is None
        server.close()
        await server.wait_closed()
    with caplog.at_level(logging.WARNING, logger="sparring.protocol.client"):
        run(scenario())
    text = caplog.text
    assert "before the hello" in text and "bad magic" in text and "unknown type" in text
    assert "has 3 joints, frame carries 2" in text


def test_a_slow_consumer_gets_the_newest_frames() -> None:
    async def scenario() -> None:
        event = msg.event_json(msg.Event("tracking_ok", 1.0))
        server, port = await start(sending(hello(), *(frame(i) for i in range(10)), event))
        async with StreamClient("127.0.0.1", port, max_pending_frames=2) as client:
            while client.frames_dropped < 8:  # let all frames arrive before reading any
                await asyncio.sleep(0.01)
            got = await take(client.messages(), 4)
            assert isinstance(got[0], msg.Hello) and isinstance(got[3], msg.Event)
            assert frame_ids(got) == [8, 9]
            assert client.latest_frame is not None and client.latest_frame.frame_id == 9
        server.close()
        await server.wait_closed()
    run(scenario())


def test_iteration_ends_after_close() -> None:
    async def scenario() -> None:
        server, port = await start(sending(hello()))
        client = StreamClient("127.0.0.1", port)
        client.start()
        items = []
        async for item in client:
            items.append(item)
            await client.close()
        assert len(items) == 1 and isinstance(items[0], msg.Hello)
        server.close()
        await server.wait_closed()
    run(scenario())


def test_a_bad_address_is_refused_up_front() -> None:
    with pytest.raises(ValueError):
        StreamClient("127.0.0.1", 80, path="no-slash")


def serve_in_thread(handler: Handler) -> tuple[int, Callable[[], None]]:
    """A server on its own event loop thread (the render node test drives threads, not a loop)."""
    ready: queue.Queue[tuple[int, asyncio.AbstractEventLoop, asyncio.Event]] = queue.Queue()

    async def body() -> None:
        server, port = await start(handler)
        stop = asyncio.Event()
        ready.put((port, asyncio.get_running_loop(), stop))
        await stop.wait()
        server.close()
        await server.wait_closed()

    thread = threading.Thread(target=lambda: asyncio.run(body()), daemon=True)
    thread.start()
    port, loop, stop = ready.get(timeout=10)

    def shutdown() -> None:
        loop.call_soon_threadsafe(stop.set)
        thread.join(10)
    return port, shutdown


def test_render_node_usage_from_the_readme() -> None:
    port, shutdown = serve_in_thread(sending(hello(), *(frame(i) for i in range(5))))
    client = StreamClient("127.0.0.1", port)
    network = threading.Thread(target=lambda: asyncio.run(client.run()), daemon=True)
    network.start()
    try:
        deadline = time.monotonic() + 20  # a bound against hanging, not a speed assertion
        while (client.latest_frame is None or client.latest_frame.frame_id < 4) \
                and time.monotonic() < deadline:
            time.sleep(0.01)
        latest = client.latest_frame
        assert latest is not None and latest.frame_id == 4
        fighter = latest.fighters[0]
        sk = client.skeleton_for(fighter.fighter_id, fighter.generation)
        assert sk is not None and sk.joint_count == fighter.local_rotations.shape[0] == 3
    finally:
        client.stop_threadsafe()
        network.join(10)
        shutdown()
    assert not network.is_alive()  # run() returned after stop_threadsafe()
