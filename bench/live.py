"""A real server on free loopback ports, run in a thread: for benchmarks and live tests."""

from __future__ import annotations

import asyncio
import dataclasses
import json
import os
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import IO, Any

from sparring.server import app, config
from sparring.server.behaviour.clips import ClipLibrary, builtin_library
from sparring.server.behaviour.strike import Planner, builtin_planner
from sparring.server.motion import characters

_CACHE: dict[str, object] = {}


def library() -> ClipLibrary:
    if "library" not in _CACHE:
        _CACHE["library"] = builtin_library()
    lib = _CACHE["library"]
    assert isinstance(lib, ClipLibrary)
    return lib


def planner() -> Planner:
    if "planner" not in _CACHE:
        _CACHE["planner"] = builtin_planner()
    p = _CACHE["planner"]
    assert isinstance(p, Planner)
    return p


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclasses.dataclass
class Live:
    server: app.Server
    http_port: int
    osc_port: int
    dtrack_port: int
    loop: asyncio.AbstractEventLoop

    def call(self, fn: Any, *args: Any) -> Any:
        """Run ``fn(*args)`` on the server's loop and return its result."""
        return asyncio.run_coroutine_threadsafe(_call(fn, *args), self.loop).result(5)


async def _call(fn: Any, *args: Any) -> Any:
    return fn(*args)


@contextmanager
def running(**overrides: Any) -> Iterator[Live]:
    values: dict[str, Any] = {
        "http_port": 0,
        "osc_port": free_udp_port(),
        "dtrack_port": free_udp_port(),
        "replay": False,
        "token": "test-token",
        "record_dir": "",
    }
    values.update(overrides)
    cfg = config.load(None, values, environ={})
    ready = threading.Event()
    box: dict[str, Any] = {}

    def on_ready(r: app.Running) -> None:
        box["running"] = r
        box["loop"] = asyncio.get_running_loop()
        ready.set()

    def main() -> None:
        try:
            asyncio.run(app.run(cfg, library(), characters.library(), planner(), on_ready=on_ready))
        except asyncio.CancelledError:
            pass
        except BaseException as exc:  # surfaced to the test below
            box["error"] = exc
            ready.set()

    thread = threading.Thread(target=main, name="live-server", daemon=True)
    thread.start()
    assert ready.wait(20), "the server did not start"
    if "error" in box:
        raise box["error"]
    r: app.Running = box["running"]
    loop: asyncio.AbstractEventLoop = box["loop"]
    try:
        yield Live(r.server, r.http_port, r.server.osc_port or 0, r.server.dtrack_port or 0, loop)
    finally:
        r.shutdown()
        thread.join(10)
        assert not thread.is_alive(), "the server did not stop"


@dataclasses.dataclass
class Remote:
    """A server in its own process (so the measuring client does not share its GIL)."""

    process: subprocess.Popen[bytes]
    http_port: int
    osc_port: int
    dtrack_port: int


def free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def subprocess_server(
    *extra: str,
    token: str = "test-token",
    timeout_s: float = 30.0,
    env: dict[str, str] | None = None,
    preexec_fn: Callable[[], None] | None = None,
    stderr: int | IO[bytes] = subprocess.PIPE,
) -> Iterator[Remote]:
    """``sparring serve`` on free ports, replay off unless ``extra`` turns it on.

    ``env``: added to this process's environment; ``preexec_fn``: run in the child before
    it starts (e.g. to lower a resource limit); ``stderr``: where the server's goes.
    """
    http, osc, dtrack = free_tcp_port(), free_udp_port(), free_udp_port()
    cmd = [
        sys.executable,
        "-m",
        "sparring.server.cli",
        "serve",
        "--http-port",
        str(http),
        "--osc-port",
        str(osc),
        "--dtrack-port",
        str(dtrack),
        "--token",
        token,
        *(extra or ("--no-replay",)),
    ]
    if "--record-dir" not in extra:
        cmd += ["--record-dir", ""]
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.DEVNULL,
        stderr=stderr,
        env={**os.environ, **(env or {})},
        preexec_fn=preexec_fn,
    )
    try:
        _wait_healthy(proc, http, timeout_s)
        yield Remote(proc, http, osc, dtrack)
    finally:
        terminate(proc)


def terminate(proc: subprocess.Popen[Any], timeout_s: float = 10.0) -> None:
    """Ask a process to stop (SIGTERM); kill it if it has not within ``timeout_s``."""
    proc.terminate()
    try:
        proc.wait(timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()


def _wait_healthy(proc: subprocess.Popen[bytes], port: int, timeout_s: float) -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if proc.poll() is not None:
            err = proc.stderr.read().decode() if proc.stderr else ""
            raise RuntimeError(f"the server exited ({proc.returncode}): {err[-2000:]}")
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/health", timeout=1) as r:
                if r.status == 200:
                    return
        except OSError:
            time.sleep(0.1)
    raise RuntimeError("the server did not answer /api/health in time")


def wait_warm(port: int, timeout_s: float = 120.0) -> float:
    """Seconds until the server on ``port`` has its planner and bodies ready: a benchmark
    measures the running server, not its start-up's last builds (they load the machine)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/health", timeout=10) as r:
            h = json.load(r)
        if h["planner_ready"] and h["bodies_ready"]:
            return time.monotonic() - t0
        time.sleep(0.2)
    raise RuntimeError(f"the server was not warm after {timeout_s:.0f} s")
