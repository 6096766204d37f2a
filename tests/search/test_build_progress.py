"""`sparring db build` draws progress bars on a terminal only; a log gets one summary line."""

from __future__ import annotations

import fcntl
import json
import os
import struct
import subprocess
import sys
import termios
import threading
from pathlib import Path

from tests.conftest import MOCAP

FOLDER = MOCAP / "bandai-namco-1"  # five clips: a quick build


def _build_cmd(out: Path) -> list[str]:
    return [
        sys.executable,
        "-m",
        "sparring.server.cli",
        "db",
        "build",
        str(FOLDER),
        "--out",
        str(out),
    ]


def test_into_a_pipe_there_is_no_carriage_return_and_one_summary_line(tmp_path: Path) -> None:
    out = tmp_path / "b.npz"
    done = subprocess.run(
        _build_cmd(out), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=300, check=False
    )
    text = done.stdout.decode()
    assert done.returncode == 0, text
    assert "\r" not in text
    lines = text.splitlines()
    assert len(lines) == 1, text
    summary = json.loads(lines[0])
    assert summary["out"] == str(out) and summary["clips"] == 5 and summary["sources"] == 5
    assert out.is_file()


def _drain(fd: int, into: list[bytes]) -> None:
    """Read a pseudo-terminal until its other side is closed (so the writer never blocks)."""
    while True:
        try:
            chunk = os.read(fd, 65536)
        except OSError:  # EIO: the process that held the terminal has exited
            return
        if not chunk:
            return
        into.append(chunk)


def test_on_a_terminal_the_bars_are_drawn_beside_the_summary(tmp_path: Path) -> None:
    leader, follower = os.openpty()
    # a fresh pseudo-terminal is 0 columns wide; a real one has a size
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    chunks: list[bytes] = []
    reader = threading.Thread(target=_drain, args=(leader, chunks), daemon=True)
    reader.start()
    try:
        cmd = _build_cmd(tmp_path / "b.npz")
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=follower)
        os.close(follower)
        stdout, _ = proc.communicate(timeout=300)
        reader.join(timeout=30)
    finally:
        os.close(leader)
    bars = b"".join(chunks).decode(errors="replace")
    assert proc.returncode == 0, bars
    assert "\r" in bars and "clips" in bars and "links" in bars and "100%" in bars
    assert len(stdout.decode().splitlines()) == 1  # stdout stays the JSON summary
