"""Wiring: one asyncio process with the tick, the input edges, the web app and the replay.

Only the event loop's thread touches the world. Input edges append samples and OSC
commands to an inbox that the tick drains; web requests (orders, character changes)
are applied as they arrive, between awaits, so they need no lock and answer at once.
Strike planning runs in a worker thread; the tick waits a few milliseconds at most for
a plan submitted since the last tick, so an order is usually struck in the next frame.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import secrets
import sys
import time
import warnings
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass
from typing import Any

import numpy as np

from sparring.clients.tracker_replay import sender, synthetic
from sparring.protocol import frame as wire
from sparring.protocol import messages
from sparring.server import health, record, startup, stopping
from sparring.server.behaviour.clips import ClipLibrary
from sparring.server.behaviour.limbs import LIMBS
from sparring.server.behaviour.planning import PlanningWorker
from sparring.server.behaviour.strike import Planner, PlanRequest, StrikePlan
from sparring.server.behaviour.world import Answer, World
from sparring.server.collector import GcWatch, IdleCollector
from sparring.server.config import Config
from sparring.server.failures import FailureLog
from sparring.server.input import calibration
from sparring.server.input.dtrack_server import DTrackInput
from sparring.server.input.osc_server import OscInput
from sparring.server.input.rejects import RejectCounter
from sparring.server.input.samples import CharacterCommand, MarkersSample, OrderCommand, PoseSample
from sparring.server.input.sources import SourceStats
from sparring.server.input.vrpn import VrpnTrackerClient
from sparring.server.input.xr_input import XrInput
from sparring.server.motion import pose_kernels
from sparring.server.motion.characters import Character
from sparring.server.output.api import create_app
from sparring.server.output.bodies import BodyCache
from sparring.server.output.connections import (
    ConnectionGuard,
    quiet_edges,
    widen_listen_queues,
)
from sparring.server.output.stream import Broadcaster

logger = logging.getLogger(__name__)
WAKE_EARLY_S = 0.003  # the tick's wake-up ahead of its deadline (see _tick_loop)
SWITCH_INTERVAL_S = 0.001  # see run
LATE_TICK_S = 0.005  # a tick this late is remembered with its time (issue 14's bound)
EXTRA_TICK_GUESS_S = 0.008  # an extra tick's cost until some were measured (2.9-8 ms here)


@dataclass
class _Request:
    kind: str  # "order" | "character"
    value: str
    fighter_id: int | None
    source: str


class Server:
    """The running server's state; ``start``/``stop`` around ``create_app``'s lifespan."""

    def __init__(
        self,
        cfg: Config,
        library: ClipLibrary,
        characters: dict[str, Character],
        planner: Planner | None = None,
        bound: startup.Bound | None = None,
    ) -> None:
        """``planner``: plan strikes in a thread with it; None: in a planning process.
        ``bound``: the OSC and DTrack sockets to serve (None: the edges bind their own)."""
        self.cfg = cfg
        self._bound = bound
        self.token = cfg.token or secrets.token_urlsafe(18)
        self.tracker_token = cfg.tracker_token or secrets.token_urlsafe(18)
        self._t0 = time.monotonic()
        self.rejects = RejectCounter()
        self.planning = PlanningWorker(cfg, planner)
        self.bodies = BodyCache(self.planning.call)  # built off the interpreter lock
        if characters:  # the compiled pose kernels loaded before the first tick
            pose_kernels.warm(next(iter(characters.values())).skeleton)
        self.world = World(cfg, library, characters, self._submit, 0.0)
        self._loop: asyncio.AbstractEventLoop | None = None
        self._warm_ups: list[Future[StrikePlan]] = []
        self.stream = Broadcaster()
        self.supervisors = Broadcaster()
        self._samples: deque[PoseSample] = deque(maxlen=4096)
        self._markers: deque[MarkersSample] = deque(maxlen=64)
        self._requests: deque[_Request] = deque(maxlen=1024)
        self.lateness_s: deque[float] = deque(maxlen=3600)
        # (deadline on time.monotonic's clock, which is the machine's: comparable with
        # another process's, s; lateness s) of the ticks later than LATE_TICK_S
        self.late_ticks: deque[tuple[float, float]] = deque(maxlen=256)
        self.tick_cost_s: deque[float] = deque(maxlen=3600)  # each regular tick's compute
        self.extra_cost_s: deque[float] = deque(maxlen=600)  # ticks for plans and contacts
        self.gc_watch = GcWatch(self.now_s)
        self.collector = IdleCollector(cfg.gc, self.gc_watch)
        self.ticks = 0
        self._contact_ticks: set[float] = set()
        self._ticked_for_s = float("nan")  # the deadline an extra tick stood in for
        self.tick_failures = FailureLog(logger, "tick")
        self.after_tick: list[Callable[[], None]] = []  # the edges' per-tick work (pacing)
        self._tasks: list[asyncio.Task[Any]] = []
        self._edges: list[Any] = []
        self.log = (
            record.SessionLog(record.new_path(cfg.record_dir), cfg) if cfg.record_dir else None
        )
        self.osc_port: int | None = None
        self.dtrack_port: int | None = None
        self.sources: list[SourceStats] = []  # each edge's own, in /api/health
        self.xr = XrInput(self.on_sample, self.rejects, head_body=cfg.tracking.head_body,
                          clock=self.now_s, on_tracker=self._headset_came)  # fmt: skip
        self._simulated: asyncio.Task[None] | None = None
        self._head_sample_s: float | None = None

    def now_s(self) -> float:
        """Server time: monotonic seconds since start."""
        return time.monotonic() - self._t0

    # -- inbox (called by edges and handlers, from the event loop) --------------

    def on_sample(self, sample: PoseSample) -> None:
        if sample.body == self.cfg.tracking.head_body:
            self._samples.append(sample)
            self._head_sample_s = sample.t_s
        elif sample.body in LIMBS:
            self._limb_now(sample)

    def _limb_now(self, sample: PoseSample) -> None:
        """A hand or foot is judged as it arrives, not at the next tick: a punch lasts about
        as long as ten ticks, and waiting for one would spend a third of the time to block."""
        if self.log is not None:
            self.log.head(sample)
        try:
            self.world.offer_sample(sample)
        except Exception as exc:  # a bad limb sample costs that sample only
            self.tick_failures.record("limb", exc)

    def inputs(self) -> health.Inputs:
        """The inputs as health sees them now."""
        replay = self.cfg.replay_enabled
        return health.Inputs(self.cfg, self.sources, self._head_sample_s, replay, self.now_s())

    def on_markers(self, sample: MarkersSample) -> None:
        self._markers.append(sample)

    def on_command(self, cmd: OrderCommand | CharacterCommand) -> None:
        kind, value = (
            ("order", cmd.order) if isinstance(cmd, OrderCommand) else ("character", cmd.name)
        )
        self._requests.append(_Request(kind, value, None, cmd.source))

    async def request(self, kind: str, value: str, fighter_id: int | None, source: str) -> Answer:
        """An order or a character change, answered at once.

        The world is only ever touched from the event loop's thread, between awaits, so a
        request is applied here without waiting for the tick: an order's target is the head
        as it is now, and its planning starts now, so the next tick can already play it.
        """
        return self._apply(_Request(kind, value, fighter_id, source), self.now_s())

    def _apply(self, req: _Request, now_s: float) -> Answer:
        if self.log is not None:
            self.log.request(req.kind, req.value, req.fighter_id, now_s)
        if req.kind == "order":
            return self.world.order(req.value, now_s, req.fighter_id)
        if req.kind == "autonomy":
            return self.world.set_autonomous(req.value == "on", now_s)
        return self.world.set_character(req.value, now_s, req.fighter_id)

    # -- strike planning ---------------------------------------------------------

    def _submit(self, job: PlanRequest) -> Future[StrikePlan]:
        """Plan in the worker thread; when the plan is done, tick at once to start the strike
        instead of waiting for the next deadline (the simulation is driven by time, so an
        extra step between two deadlines is just a finer step)."""
        future = self.planning.submit(job)
        future.add_done_callback(self._plan_done)
        return future

    def _plan_done(self, _future: Future[StrikePlan]) -> None:
        """(planning thread) Tick at once, unless the server stopped meanwhile."""
        loop = self._loop
        if loop is not None:
            with contextlib.suppress(RuntimeError):  # the loop closed as the plan finished
                loop.call_soon_threadsafe(self._extra_tick)

    @property
    def planner_ready(self) -> bool:
        """Whether strike planning has started and run every order once (warm caches)."""
        return bool(self._warm_ups) and all(
            f.done() and not f.cancelled() and f.exception() is None for f in self._warm_ups
        )

    def _extra_tick(self) -> None:
        """A tick between deadlines (a plan done, a contact due). One that could still be
        running at the next deadline is that deadline's tick, a little early: the deadline's
        own is skipped, so a strike's start or contact never makes the grid's tick late."""
        if self._loop is None:
            return  # stopped: the world is no longer stepped
        now = self.now_s()
        if stands_in(self.gc_watch.next_deadline_s - now, list(self.extra_cost_s)[-32:]):
            self._ticked_for_s = self.gc_watch.next_deadline_s
        self._timed_step(now, "extra tick", self.extra_cost_s)

    def _timed_step(self, now_s: float, kind: str, costs_s: deque[float]) -> None:
        """``step``, its failure counted (the stream goes on), its compute time kept."""
        t0 = time.perf_counter()
        try:
            self.step(now_s)
        except Exception as exc:
            self.tick_failures.record(kind, exc)
        costs_s.append(time.perf_counter() - t0)

    # -- tick --------------------------------------------------------------------

    def _drain(self, now_s: float) -> None:
        log = self.log
        while self._samples:
            sample = self._samples.popleft()
            if log is not None:
                log.head(sample)
            self.world.offer_sample(sample)
        while self._markers:
            markers = self._markers.popleft()
            if log is not None:
                log.markers(markers)
            self.world.offer_markers(markers)
        while self._requests:
            self._apply(self._requests.popleft(), now_s)

    def step(self, now_s: float) -> None:
        """One tick: inputs in, world forward, frame and messages out."""
        self._drain(now_s)
        if self.log is not None:
            self.log.tick(now_s)
        out = self.world.tick(now_s)
        for where, exc in out.errors:
            self.tick_failures.record(where, exc)
        for fid in out.skeleton_changed:
            self.stream.publish_text(messages.skeleton_json(self.fighter_message(fid)))
        for event in out.events:
            text = messages.event_json(event)
            self.stream.publish_text(text)
            self.supervisors.publish_text(text)
            if self.log is not None:
                self.log.event(event)
        self.stream.publish_frame(wire.encode_frame(out.frame))
        self.ticks += 1
        self._tick_at_contacts(now_s)
        if self.log is not None:
            self.log.maybe_flush()

    def _tick_at_contacts(self, now_s: float) -> None:
        """A tick exactly at each coming contact: a strike started by an extra tick is off the
        deadline grid, and a fast fist moves centimetres between two deadlines."""
        loop = self._loop
        if loop is None:
            return
        self._contact_ticks = {t for t in self._contact_ticks if t > now_s - 1.0}
        for t in self.world.contacts_due_s():
            if t not in self._contact_ticks:
                self._contact_ticks.add(t)
                loop.call_later(max(0.0, t - self.now_s()), self._extra_tick)

    async def _tick_loop(self) -> None:
        period = 1.0 / self.cfg.rate_hz
        deadline = self.now_s()
        while True:
            now = self.now_s()
            if self._ticked_for_s == deadline:  # an extra tick made this deadline's frame
                self.lateness_s.append(0.0)
            else:
                late_s = max(0.0, now - deadline)
                self.lateness_s.append(late_s)
                if late_s > LATE_TICK_S:
                    self.late_ticks.append((self._t0 + deadline, late_s))
                self.gc_watch.where = "tick"
                self._timed_step(now, "tick", self.tick_cost_s)
                self.gc_watch.where = "loop"
            for call in self.after_tick:
                call()
            deadline += period
            if self.now_s() > deadline + period:
                deadline = self.now_s()  # fell behind by more than a tick: do not try to catch up
            self.gc_watch.next_deadline_s = deadline
            self.collector.collect(deadline - self.now_s())
            await asyncio.sleep(max(0.0, deadline - self.now_s() - WAKE_EARLY_S))
            # asyncio runs the callbacks of ready sockets before a due timer, and the woken
            # task a loop pass later: a burst of viewer or OSC traffic lands ahead of the
            # tick. Woken a little early, the rest is slept in the OS (the loop waits: I/O
            # is served after the tick), so the tick starts on its deadline.
            rest_s = deadline - self.now_s()
            if rest_s > 0.0:
                time.sleep(rest_s)

    # -- messages ----------------------------------------------------------------

    def fighter_message(self, fid: int) -> messages.Fighter:
        f = self.world.fighters[fid]
        s = f.character.skeleton
        skel = messages.Skeleton(s.names, s.parents, s.offsets_m, dict(f.character.strike_joints))
        return messages.Fighter(fid, f.character.name, f.generation, skel)

    def hello_json(self) -> str:
        return messages.hello_json(
            self.cfg.rate_hz, [self.fighter_message(fid) for fid in self.world.fighters]
        )

    # -- lifecycle ---------------------------------------------------------------

    async def start(self) -> None:
        self._loop = asyncio.get_running_loop()
        for fighter in self.world.fighters.values():
            # Strike planning's first call builds caches; do it before anyone orders.
            pose = fighter.pose_root(0.0)
            self._warm_ups.append(
                self.planning.submit(PlanRequest("warm_up", fighter.character, pose_root=pose))
            )
        await self._start_edges()
        self.collector.start()  # after start-up allocated what it keeps
        self.gc_watch.install()
        self._tasks.append(asyncio.create_task(self._tick_loop(), name="tick"))
        if self.cfg.replay_enabled:
            self._simulated = asyncio.create_task(self._replay(), name="replay")
            self._tasks.append(self._simulated)

    async def _start_edges(self) -> None:
        cfg, t = self.cfg, self.cfg.tracking
        cal = calibration.preset(t.calibration)
        if cfg.osc_port:
            osc = OscInput(
                self.on_sample,
                self.on_command,
                self.rejects,
                host=cfg.host,
                port=cfg.osc_port,
                quat_order=t.osc_quat_order,  # type: ignore[arg-type]
                calibration=cal,
                dtrack_bodies=t.names(t.dtrack_bodies),
                command_networks=cfg.osc_order_sources,
                clock=self.now_s,
            )
            self.osc_port = (await osc.start(self._bound.osc if self._bound else None))[1]
            self._edges.append(osc)
            self.sources.append(osc.stats)
        if cfg.dtrack_port:
            dt = DTrackInput(
                self.on_sample,
                self.rejects,
                on_markers=self.on_markers,
                host=cfg.host,
                port=cfg.dtrack_port,
                body_names=t.names(t.dtrack_bodies),
                calibration=calibration.preset(t.dtrack_calibration),
                clock=self.now_s,
            )
            self.dtrack_port = (await dt.start(self._bound.dtrack if self._bound else None))[1]
            self._edges.append(dt)
            self.sources.append(dt.stats)
        for url in cfg.vrpn:
            vrpn = VrpnTrackerClient(
                url,
                self.on_sample,
                self.rejects,
                sensor_bodies=t.names(t.vrpn_sensors),
                calibration=cal,
                clock=self.now_s,
            )
            await vrpn.start()
            self._edges.append(vrpn)
            self.sources.append(vrpn.stats)
        self.sources.append(self.xr.stats)  # /ws/tracker, served by the web app

    def _headset_came(self) -> None:
        """A headset tracker connected: a simulated user on by default (no ``--replay``) stops
        for good, or the head tracker would keep it, the source in use, over the headset."""
        if self.cfg.replay is None and self._simulated is not None and not self._simulated.done():
            logger.info("a headset tracker connected: the simulated user stops")
            self._simulated.cancel()

    async def _replay(self) -> None:
        """The simulated user (a source of its own): real OSC datagrams to our own port, or
        straight in if OSC is off."""
        stats = SourceStats("replay", "internal", connected=True)
        self.sources.append(stats)
        try:
            await self._replay_track(stats)
        finally:
            stats.connected = False

    async def _replay_track(self, stats: SourceStats) -> None:
        def pose_at(t_s: float) -> Any:
            stats.packet(self.now_s())
            return synthetic.head_pose(t_s)

        if self.osc_port:
            encode = sender.osc_pose_datagram(self.cfg.tracking.head_body)
            await sender.send_track(
                "127.0.0.1", self.osc_port, pose_at, encode, rate_hz=self.cfg.replay_rate_hz
            )
            return
        period = 1.0 / self.cfg.replay_rate_hz
        while True:
            now = self.now_s()
            pos, q = pose_at(now)
            self.on_sample(
                PoseSample(
                    self.cfg.tracking.head_body, now, np.asarray(pos), np.asarray(q), "replay"
                )
            )
            await asyncio.sleep(period)

    async def stop(self) -> None:
        self._loop = None  # plans finishing from now on tick nothing
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            with contextlib.suppress(asyncio.CancelledError):
                await task
        self._tasks.clear()
        self.collector.stop()
        self.gc_watch.uninstall()
        for edge in self._edges:
            await edge.stop()
        self._edges.clear()
        self.planning.shutdown()
        if self.log is not None:
            self.log.close()


def stands_in(to_deadline_s: float, recent_costs_s: list[float]) -> bool:
    """Whether an extra tick starting ``to_deadline_s`` before the next deadline is that
    deadline's tick: it could still be running then (its recent costs, the wake-up lead)."""
    cost_s = max(recent_costs_s) if recent_costs_s else EXTRA_TICK_GUESS_S
    return to_deadline_s < WAKE_EARLY_S + cost_s


@dataclass(frozen=True)
class Running:
    server: Server
    http_port: int
    shutdown: Callable[[], None]  # ask for a graceful stop (safe from any thread)


async def run(
    cfg: Config,
    library: ClipLibrary,
    characters: dict[str, Character],
    planner: Planner | None = None,
    on_ready: Callable[[Running], object] | None = None,
    bound: startup.Bound | None = None,
) -> None:
    """Serve until cancelled (or SIGINT/SIGTERM); ``on_ready`` is called once serving.

    ``planner``: plan strikes in a thread with it; None: in a planning process of its own.
    ``bound``: the sockets to serve (``startup.bind``; None: bound here, first).
    """
    with warnings.catch_warnings():
        # uvicorn warns at import about its legacy websockets module; we use the sans-I/O one.
        warnings.simplefilter("ignore", DeprecationWarning)
        import uvicorn

    guard = ConnectionGuard.for_config(cfg)  # the fd budget, refused before anything starts
    bound = bound or startup.bind(cfg)
    server = Server(cfg, library, characters, planner, bound)
    server.after_tick.append(guard.pacer.release)  # new connections read a few per tick
    config = uvicorn.Config(
        create_app(server, guard),
        host=cfg.host,
        port=cfg.http_port,
        log_level="warning",
        ws="websockets-sansio",
        # A WebSocket message a little over max_body_bytes gets the app's own error reply;
        # one far over it is refused by uvicorn (1009) before it is buffered.
        ws_max_size=max(1 << 16, 4 * cfg.max_body_bytes),
        # Frames of float32 rotations hardly compress, and deflating each frame once per
        # viewer was most of the fan-out's cost (sparring bench soak): no compression.
        ws_per_message_deflate=False,
        lifespan="on",
        access_log=False,
        timeout_graceful_shutdown=5,  # a client that stops reading cannot hold the shutdown
        **guard.uvicorn_options(),  # connection cap, head and keep-alive timeouts
    )
    quiet_edges(asyncio.get_running_loop())
    # A thread holding the interpreter lock (the planning pool's result reader, FastAPI's
    # route threads) keeps the tick's wake-up waiting up to one switch interval (5 ms).
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    web = uvicorn.Server(config)
    try:
        with stopping.on_signals(lambda: setattr(web, "should_exit", True)):
            serving = asyncio.create_task(web.serve(sockets=[bound.http]))
            while not web.started:
                if serving.done():
                    await serving  # startup failed: raise its error
                    raise OSError(f"could not serve on {cfg.host}:{cfg.http_port}")
                await asyncio.sleep(0.01)
            widen_listen_queues(web.servers)
            port = bound.http.getsockname()[1]
            if on_ready is not None:
                on_ready(Running(server, port, lambda: setattr(web, "should_exit", True)))
            await serving
    finally:
        bound.close()
