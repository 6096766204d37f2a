"""`sparring serve` refuses to start, in one line and exit 2, when it could not do its job.

Each case is a real subprocess: a bad database or clip folder, a port already taken,
a malformed --vrpn. None of them may print "running" (the old server did, then
answered 500 and froze), and none may print a traceback.
"""

from __future__ import annotations

import argparse
import shutil
import socket
from collections.abc import Iterator
from pathlib import Path

import pytest

from sparring.server import commands, startup
from sparring.server.cli import main
from tests.conftest import MOCAP
from tests.server.serve_process import Ended, fail

ACCAD = MOCAP / "accad-male2"


@pytest.fixture(scope="module")
def accad_db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("db") / "accad.db"
    assert main(["db", "build", str(ACCAD), "--out", str(out)]) == 0
    return out


def _one_line(ended: Ended, *expected: str) -> str:
    """The one line ``sparring serve`` printed, checked for the words it must hold."""
    lines = ended.stderr.strip().splitlines()
    assert ended.code == 2, ended
    assert len(lines) == 1 and "Traceback" not in ended.stderr, ended.stderr
    for word in expected:
        assert word in lines[0], (word, lines[0])
    return lines[0]


def _damaged(db: Path, out: Path) -> Path:
    """A copy with one bit flipped inside the largest member: its CRC no longer matches."""
    data = bytearray(db.read_bytes())
    data[len(data) // 2] ^= 0x01
    out.write_bytes(bytes(data))
    return out


def test_a_truncated_empty_missing_or_damaged_database_is_refused(
    accad_db: Path, tmp_path: Path
) -> None:
    truncated = tmp_path / "truncated.db"
    truncated.write_bytes(accad_db.read_bytes()[:48000])
    empty = tmp_path / "empty.db"
    empty.write_bytes(b"")
    cases = {
        truncated: "not a readable database file",
        empty: "not a readable database file",
        tmp_path / "missing.db": "no such database file",
        _damaged(accad_db, tmp_path / "crc.db"): "not a readable database file",
    }
    for path, problem in cases.items():
        ended = fail("--db", str(path), "--motions", str(ACCAD))
        _one_line(ended, "--db", str(path), problem)


def test_a_missing_motions_folder_or_clip_is_refused(accad_db: Path, tmp_path: Path) -> None:
    nowhere = tmp_path / "nowhere"
    ended = fail("--db", str(accad_db), "--motions", str(nowhere))
    _one_line(ended, "--motions", str(nowhere), "no such folder")
    partial = tmp_path / "partial"
    shutil.copytree(ACCAD, partial)
    (partial / "Male2_E1_JabLeft.bvh").unlink()
    ended = fail("--db", str(accad_db), "--motions", str(partial))
    _one_line(ended, "--db", str(accad_db), str(partial / "Male2_E1_JabLeft.bvh"), "missing")


@pytest.fixture
def taken() -> Iterator[tuple[int, int]]:
    """A TCP and a UDP port on loopback held by someone else."""
    tcp = socket.socket()
    udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    with tcp, udp:
        tcp.bind(("127.0.0.1", 0))
        tcp.listen()
        udp.bind(("127.0.0.1", 0))
        yield tcp.getsockname()[1], udp.getsockname()[1]


def test_a_port_in_use_is_one_line_naming_the_flag_and_address(taken: tuple[int, int]) -> None:
    tcp, udp = taken
    cases = [
        (("--http-port", str(tcp), "--osc-port", "0", "--dtrack-port", "0"), "--http-port", tcp),
        (("--http-port", "0", "--osc-port", str(udp), "--dtrack-port", "0"), "--osc-port", udp),
        (("--http-port", "0", "--osc-port", "0", "--dtrack-port", str(udp)), "--dtrack-port", udp),
    ]
    for args, flag, port in cases:
        _one_line(fail(*args), flag, f"127.0.0.1:{port}", "in use")


def test_a_malformed_vrpn_address_is_refused_at_once() -> None:
    seconds = []
    for url in ("tcp://127.0.0.1:3883", "Head0@udp://127.0.0.1:3883",
                "Head0@tcp://127.0.0.1:99999", "@tcp://127.0.0.1:3883"):  # fmt: skip
        ended = fail("--vrpn", url, "--http-port", "0")
        _one_line(ended, "--vrpn", url)
        seconds.append(ended.seconds)
    print(f"malformed --vrpn refused after {min(seconds):.2f}-{max(seconds):.2f} s")


def test_a_malformed_vrpn_address_in_a_configuration_file_is_refused(tmp_path: Path) -> None:
    toml = tmp_path / "sparring.toml"
    toml.write_text('vrpn = ["Head0@udp://127.0.0.1:3883"]\n')
    line = _one_line(fail("--config", str(toml), "--http-port", "0"), "vrpn", "Head0@udp://")
    assert "--vrpn" not in line  # it did not come from the flag


def test_the_arguments_are_checked_before_anything_loads_or_binds(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def slow(*_args: object) -> None:
        raise AssertionError("a slow start-up step ran before the arguments were checked")

    for name in ("check_planning", "bind"):
        monkeypatch.setattr(startup, name, slow)
    monkeypatch.setattr(commands, "builtin_library", slow)
    args = argparse.Namespace(**{**_serve_defaults(), "vrpn": ["tcp://127.0.0.1:3883"]})
    with pytest.raises(startup.StartupError, match="--vrpn"):
        commands._run(args)


def _serve_defaults() -> dict[str, object]:
    parser = argparse.ArgumentParser()
    commands._configure(parser)
    return vars(parser.parse_args([]))
