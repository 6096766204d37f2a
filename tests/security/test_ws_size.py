"""WebSocket messages far past max_body_bytes are refused by the server, never buffered."""

from __future__ import annotations

import asyncio

import pytest
import websockets

from sparring.bench.live import running


@pytest.mark.parametrize("path", ["/ws/supervisor", "/ws/stream"])
def test_a_huge_websocket_message_closes_that_connection_only(path: str) -> None:
    with running(max_body_bytes=4096) as live:

        async def go() -> None:
            url = f"ws://127.0.0.1:{live.http_port}"
            async with websockets.connect(url + "/ws/stream") as bystander:
                await bystander.recv()  # the hello
                async with websockets.connect(url + path) as ws:
                    await ws.send("x" * 1_000_000)  # well over max(64 KiB, 4 x 4096)
                    with pytest.raises(websockets.ConnectionClosed) as info:
                        for _ in range(1000):
                            await asyncio.wait_for(ws.recv(), 5)
                    assert info.value.rcvd is not None and info.value.rcvd.code == 1009
                # The other client goes on receiving frames.
                assert isinstance(await asyncio.wait_for(bystander.recv(), 5), bytes | str)

        asyncio.run(go())
