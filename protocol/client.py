"""asyncio client of the stream (ws://host:port/ws/stream), for render nodes and tests.

It parses every message (sparring.protocol.messages for text, sparring.protocol.frame for
binary), keeps the
latest frame and the current fighters, offers the messages in order as an async iterator,
and reconnects with exponential back-off when the server goes away. A hello or frame of
another protocol version is fatal: the client closes and the iterator (and run()) raise
UnsupportedVersionError, since reconnecting would not help.

Thread use (a native render loop): run `asyncio.run(client.run())` in a thread, read
`client.latest_frame` / `client.fighters` from the render thread (both are replaced whole,
never mutated, so a reader always sees a consistent object) and end with
`client.stop_threadsafe()` then joining the thread.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections import deque
from collections.abc import AsyncIterator
from dataclasses import dataclass
from types import TracebackType

from websockets.asyncio.client import connect
from websockets.exceptions import InvalidURI, WebSocketException
from websockets.uri import parse_uri

from sparring.protocol import frame as wire
from sparring.protocol import messages
from sparring.protocol.frame import Frame
from sparring.protocol.messages import Event, Fighter, Hello, SkeletonChange

log = logging.getLogger(__name__)

DEFAULT_PATH = "/ws/stream"
MAX_MESSAGE_BYTES = 4 * 1024 * 1024


@dataclass(frozen=True)
class Disconnected:
    """The connection ended (the client is reconnecting unless it was closed)."""

    reason: str


StreamMessage = Hello | SkeletonChange | Event | Frame | Disconnected
FATAL = (wire.UnsupportedVersionError, messages.UnsupportedVersionError)


@dataclass(frozen=True)
class _End:
    """Queue sentinel: the client stopped, with the fatal error if there was one."""

    error: BaseException | None = None


class StreamClient:
    """Connects to ws://host:port{path}, reconnecting after initial_backoff_s, then factor
    times longer up to max_backoff_s (reset by each hello). At most max_pending_frames frames
    wait in the iterator's queue: a newer one evicts the oldest, so a slow consumer still sees
    fresh poses (latest_frame is always the newest). Text messages are never evicted, only
    not queued past max_queued_messages (when nobody iterates: a node reading latest_frame)."""

    def __init__(self, host: str, port: int, *, path: str = DEFAULT_PATH,
                 initial_backoff_s: float = 0.25, max_backoff_s: float = 5.0,
                 backoff_factor: float = 2.0, max_pending_frames: int = 8,
                 max_queued_messages: int = 1024, open_timeout_s: float = 5.0) -> None:
        self.url = f"ws://{host}:{port}{path}"
        try:  # a bad address is the caller's error now, not a retry loop later
            parse_uri(self.url)
        except InvalidURI as exc:
            raise ValueError(f"bad stream address {self.url!r}: {exc}") from None
        self.initial_backoff_s, self.max_backoff_s = initial_backoff_s, max_backoff_s
        self.backoff_factor, self.open_timeout_s = backoff_factor, open_timeout_s
        self.max_pending_frames, self.max_queued_messages = max_pending_frames, max_queued_messages
        self.hello: Hello | None = None
        self.latest_frame: Frame | None = None
        self.fighters: dict[int, Fighter] = {}
        self.connected = False
        self.frames_dropped = 0
        self.messages_dropped = 0
        self._items: deque[StreamMessage | _End] = deque()
        self._wakeup = asyncio.Event()
        self._pending_frames = 0
        self._closing = False
        self._task: asyncio.Task[None] | None = None
        self._loop: asyncio.AbstractEventLoop | None = None

    # ---- lifecycle ----

    async def __aenter__(self) -> StreamClient:
        self.start()
        return self

    async def __aexit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                        tb: TracebackType | None) -> None:
        await self.close()

    def start(self) -> asyncio.Task[None]:
        """Run the connection loop in a task of the running event loop."""
        if self._task is None:
            self._task = asyncio.create_task(self.run(), name=f"StreamClient {self.url}")
        return self._task

    async def close(self) -> None:
        """Stop connecting; the iterator ends after the messages already queued."""
        self._closing = True
        task, self._task = self._task, None
        if task is not None and task is not asyncio.current_task():
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError, *FATAL):
                await task
        self._push(_End())

    async def run(self) -> None:
        """Connect, read, and reconnect with back-off until close() or stop_threadsafe();
        raises on a fatal error."""
        if self._task is None:
            self._task = asyncio.current_task()
        self._loop = asyncio.get_running_loop()
        delay_s = self.initial_backoff_s
        try:
            while not self._closing:
                if await self._session():
                    delay_s = self.initial_backoff_s
                if self._closing:
                    break
                log.info("reconnecting to %s in %.2f s", self.url, delay_s)
                await asyncio.sleep(delay_s)
                delay_s = min(delay_s * self.backoff_factor, self.max_backoff_s)
        except FATAL as exc:
            log.error("giving up on %s: %s", self.url, exc)
            self.connected = False
            self._push(_End(exc))
            raise
        except asyncio.CancelledError:
            if not self._closing:
                raise
            # Stopped on purpose (close / stop_threadsafe): end like a normal return.

    def stop_threadsafe(self) -> None:
        """Stop a client whose run() is going on in another thread's event loop; from any
        thread. That run() then returns. Does nothing before run() has started."""
        loop = self._loop
        if loop is not None and not loop.is_closed():
            loop.call_soon_threadsafe(self._request_stop)

    def _request_stop(self) -> None:
        self._closing = True
        if self._task is not None:
            self._task.cancel()
        self._push(_End())

    async def _session(self) -> bool:
        """One connection, until it ends. True if a hello arrived (the server was healthy)."""
        self.hello = None
        try:
            async with connect(self.url, open_timeout=self.open_timeout_s, compression=None,
                               proxy=None, max_size=MAX_MESSAGE_BYTES) as ws:
                log.info("connected to %s", self.url)
                async for raw in ws:
                    self._handle(raw)
                reason = f"server closed the connection ({ws.close_code})"
        except (OSError, TimeoutError, WebSocketException) as exc:
            reason = f"{type(exc).__name__}: {exc}"
        self._disconnected(reason)
        return self.hello is not None

    def _disconnected(self, reason: str) -> None:
        if not self.connected:
            log.info("no connection to %s: %s", self.url, reason)
            return
        log.warning("connection to %s lost: %s", self.url, reason)
        self.connected = False
        self._push(Disconnected(reason))

    # ---- parsing (handlers only parse and enqueue) ----

    def _handle(self, raw: str | bytes) -> None:
        try:
            if isinstance(raw, str):
                self._on_text(messages.parse_message(raw))
            else:
                self._on_frame(wire.decode_frame(raw))
        except FATAL:
            raise
        except (messages.ParseError, wire.ParseError) as exc:
            log.warning("dropped a bad %s message: %s", type(raw).__name__, exc)

    def _on_text(self, msg: messages.Message) -> None:
        if isinstance(msg, Hello):
            self.hello, self.connected = msg, True
            self.fighters = {f.fighter_id: f for f in msg.fighters}
        elif isinstance(msg, SkeletonChange):
            self.fighters = {**self.fighters, msg.fighter.fighter_id: msg.fighter}
        if len(self._items) >= self.max_queued_messages:
            # Nobody is iterating (a render node reading latest_frame only): bound the memory.
            self.messages_dropped += 1
            return
        self._push(msg)

    def _on_frame(self, frame: Frame) -> None:
        if self.hello is None:
            log.warning("dropped frame %d received before the hello", frame.frame_id)
            return
        problem = self._mismatch(frame)
        if problem:
            log.warning("dropped frame %d: %s", frame.frame_id, problem)
            return
        self.latest_frame = frame
        if self._pending_frames >= self.max_pending_frames:
            self._drop_oldest_frame()
        self._pending_frames += 1
        self._push(frame)

    def _drop_oldest_frame(self) -> None:
        for i, item in enumerate(self._items):
            if isinstance(item, Frame):
                del self._items[i]
                self._pending_frames -= 1
                self.frames_dropped += 1
                return

    def _push(self, item: StreamMessage | _End) -> None:
        self._items.append(item)
        self._wakeup.set()

    def _mismatch(self, frame: Frame) -> str | None:
        """Why the frame contradicts the announced skeletons, or None."""
        for f in frame.fighters:
            known = self.fighters.get(f.fighter_id)
            if known and known.generation == f.generation \
                    and known.skeleton.joint_count != f.joint_count:
                return (f"fighter {f.fighter_id} generation {f.generation} has "
                        f"{known.skeleton.joint_count} joints, frame carries {f.joint_count}")
        return None

    # ---- consuming ----

    def skeleton_for(self, fighter_id: int, generation: int) -> messages.Skeleton | None:
        """The skeleton a frame's fighter refers to, or None if not (or no longer) known."""
        known = self.fighters.get(fighter_id)
        return known.skeleton if known and known.generation == generation else None

    async def messages(self) -> AsyncIterator[StreamMessage]:
        """Every message in arrival order (one consumer). Ends after close(); raises the
        fatal error (UnsupportedVersionError) if the client gave up."""
        while True:
            while not self._items:
                self._wakeup.clear()
                await self._wakeup.wait()
            item = self._items.popleft()
            if isinstance(item, _End):
                self._items.appendleft(item)  # later iterators end too
                if item.error is not None:
                    raise item.error
                return
            if isinstance(item, Frame):
                self._pending_frames -= 1
            yield item

    def __aiter__(self) -> AsyncIterator[StreamMessage]:
        return self.messages()
