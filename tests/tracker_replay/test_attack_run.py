"""`sparring-replay --synthetic attacker` as a user runs it: a subprocess sending to a real UDP
socket, aiming at the head a real HTTP server gives, writing the truth as it punches."""

from __future__ import annotations

import contextlib
import json
import os
import socket
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path

import pytest
from pythonosc.osc_packet import OscPacket

import sparring
from sparring.clients.tracker_replay import cli
from sparring.server.input import dtrack, osc_parse
from tests.tracker_replay.test_fighter_place import STATE, StateServer

# The code under test, not whatever copy the environment installed.
ENV = {**os.environ, "PYTHONPATH": str(Path(sparring.__path__[0]).parent)}
TRUTH_KEYS = {
    "index", "kind", "hand", "body", "speed_m_s", "start_s", "onset_s", "peak_s", "contact_s",
    "end_s", "closest_m", "reaches", "target_m", "start_m", "reach_end_m", "start_distance_m",
    "onset_mono_s", "onset_wall_s", "written_mono_s", "aimed_at_state",
}  # fmt: skip


class Receiver:
    """Every datagram that reaches a loopback UDP port, read as it comes (no buffer overflow)."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self.got: list[bytes] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        while not self._stop.is_set():
            with contextlib.suppress(TimeoutError):  # wake to see the stop flag
                self.got.append(self.sock.recv(65536))

    def stop(self) -> list[bytes]:
        time.sleep(0.1)
        self._stop.set()
        self._thread.join()
        self.sock.close()
        return self.got


def replay(*args: str) -> tuple[subprocess.CompletedProcess[str], float, float]:
    before = time.monotonic()
    r = subprocess.run(
        [sys.executable, "-m", "sparring.clients.tracker_replay.cli", *args],
        capture_output=True,
        text=True,
        timeout=60,
        env=ENV,
    )
    return r, before, time.monotonic()


def test_over_osc_it_sends_three_bodies_and_logs_punches_at_the_served_head(tmp_path: Path) -> None:
    server, receiver, truth = StateServer(STATE), Receiver(), tmp_path / "truth.jsonl"
    try:
        r, before, after = replay(
            "--synthetic", "attacker", "--port", str(receiver.port), "--duration-s", "1.5",
            "--rate-hz", "120", "--server-http", server.url, "--truth", str(truth), "--seed", "3",
        )  # fmt: skip
    finally:
        server.close()
        datagrams = receiver.stop()
    assert r.returncode == 0, r.stderr
    bodies: Counter[str] = Counter()
    for data in datagrams:
        for timed in OscPacket(data).messages:
            m = timed.message
            bodies[osc_parse.parse_pose(m.address, m.params, t_s=0.0, source="osc").body] += 1
    assert set(bodies) == {"head", "hand_left", "hand_right"}
    assert len(set(bodies.values())) == 1 and bodies["head"] == len(datagrams)
    assert abs(len(datagrams) - 180) <= 1  # 1.5 s at 120 Hz
    lines = [json.loads(line) for line in truth.read_text().splitlines()]
    assert len(lines) == 1  # the first punch starts at 1 s, the next after a rest
    punch = lines[0]
    assert set(punch) == TRUTH_KEYS
    assert punch["target_m"] == STATE["fighters"][0]["head_m"] and punch["aimed_at_state"]
    assert 1.0 < punch["onset_s"] < punch["peak_s"] < punch["contact_s"] < punch["end_s"]
    assert before < punch["onset_mono_s"] <= punch["written_mono_s"] < after
    assert punch["written_mono_s"] - punch["onset_mono_s"] < 0.05  # written as it was thrown


def test_over_dtrack_one_frame_holds_the_three_bodies_by_their_ids(tmp_path: Path) -> None:
    receiver, truth = Receiver(), tmp_path / "truth.jsonl"
    try:
        r, _, _ = replay(
            "--synthetic", "attacker", "--format", "dtrack", "--port", str(receiver.port),
            "--duration-s", "1.2", "--server-http", "", "--fighter-at", "0,1.5,0.7",
            "--dtrack-ids", "head=3,hand_left=4,hand_right=5", "--truth", str(truth),
        )  # fmt: skip
    finally:
        datagrams = receiver.stop()
    assert r.returncode == 0, r.stderr
    frames = [dtrack.parse_datagram(d) for d in datagrams]
    assert abs(len(frames) - 144) <= 1  # 1.2 s at 120 Hz
    assert all([b.id for b in f.bodies] == [3, 4, 5] for f in frames)
    punch = json.loads(truth.read_text())
    assert punch["target_m"] == [0.0, 1.5, 0.7] and not punch["aimed_at_state"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--file", "rec.csv"], "--file replays a recording"),
        (["--punch-speed-m-s", "0"], "speed_m_s"),
        (["--reach-m", "0.1"], "reach_m"),
        (["--truth", "/nonexistent/folder/truth.jsonl"], "No such file"),
    ],
)
def test_settings_that_cannot_be_are_usage_errors(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main(["--synthetic", "attacker", *args]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("ids", ["head=0", "head=0,hand_left=1,hand_right=x", "nonsense"])
def test_dtrack_ids_must_name_every_body(ids: str) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["--synthetic", "attacker", "--dtrack-ids", ids])
    assert exc.value.code == 2
