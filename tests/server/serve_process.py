"""`sparring serve` as a real subprocess on free loopback ports, for start-up and shutdown tests.

The process is the leader of its own session, so a test can send a signal to its whole
process group as a terminal's Ctrl-C does (the planning process included). stderr goes
to a file, so a process that writes a lot can never block on a full pipe.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from sparring.bench.live import free_tcp_port, free_udp_port

SRC = str(Path(__file__).resolve().parents[2] / "src")


def command(*args: str) -> list[str]:
    return [sys.executable, "-m", "sparring.server.cli", "serve", "--record-dir", "", *args]


def environment() -> dict[str, str]:
    """This checkout's code first (the venv's editable install may point at another tree)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (SRC, env.get("PYTHONPATH")) if p)
    return env


@dataclass(frozen=True)
class Ended:
    code: int
    stderr: str
    seconds: float  # from start (``fail``) or from the signal (``Serving.signal``)


def fail(*args: str, timeout_s: float = 60.0) -> Ended:
    """Run ``sparring serve ARGS`` expecting it to end by itself (a start-up error)."""
    t0 = time.monotonic()
    done = subprocess.run(
        command(*args), capture_output=True, text=True, timeout=timeout_s, env=environment()
    )
    return Ended(done.returncode, done.stderr, time.monotonic() - t0)


@dataclass
class Serving:
    process: subprocess.Popen[bytes]
    http_port: int
    osc_port: int
    stderr_path: Path

    def stderr(self) -> str:
        return self.stderr_path.read_text(errors="replace")

    def signal(self, sig: int, group: bool = False, timeout_s: float = 30.0) -> Ended:
        """Send ``sig`` (to the whole process group if ``group``) and wait for the exit."""
        t0 = time.monotonic()
        if group:
            os.killpg(self.process.pid, sig)
        else:
            self.process.send_signal(sig)
        code = self.process.wait(timeout_s)
        return Ended(code, self.stderr(), time.monotonic() - t0)

    def health(self) -> dict[str, object]:
        import json

        url = f"http://127.0.0.1:{self.http_port}/api/health"
        with urllib.request.urlopen(url, timeout=2) as r:
            return dict(json.load(r))


@contextmanager
def serving(*args: str, planner_ready: bool = True, timeout_s: float = 60.0) -> Iterator[Serving]:
    """``sparring serve`` on free ports (DTrack off, no simulated user unless ``args`` say)."""
    http, osc = free_tcp_port(), free_udp_port()
    ports = ("--http-port", str(http), "--osc-port", str(osc), "--dtrack-port", "0")
    with tempfile.TemporaryDirectory() as tmp:
        err_path = Path(tmp) / "stderr"
        with open(err_path, "wb") as err:
            proc = subprocess.Popen(
                command(*ports, "--no-replay", "--token", "test-token", *args),
                stdout=subprocess.DEVNULL, stderr=err, env=environment(), start_new_session=True,
            )  # fmt: skip
        live = Serving(proc, http, osc, err_path)
        try:
            _wait_ready(live, planner_ready, timeout_s)
            yield live
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(10)


def _wait_ready(live: Serving, planner_ready: bool, timeout_s: float) -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if live.process.poll() is not None:
            raise AssertionError(f"sparring serve exited ({live.process.returncode}): "
                                 f"{live.stderr()[-2000:]}")  # fmt: skip
        try:
            if live.health()["planner_ready"] or not planner_ready:
                return
        except OSError:
            pass
        time.sleep(0.1)
    raise AssertionError("sparring serve did not get ready in time")
