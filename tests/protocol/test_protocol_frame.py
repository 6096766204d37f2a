"""Binary frame codec: golden bytes from the committed vectors, round trips, bad input."""

from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sparring.protocol import make_vectors
from sparring.protocol.frame import (
    HEADER_BYTES,
    FighterFrame,
    FighterState,
    Frame,
    ParseError,
    TrackingStatus,
    UnsupportedVersionError,
    decode_frame,
    encode_frame,
)

VECTORS = Path(__file__).resolve().parents[2] / "protocol" / "vectors"
FRAME_VECTORS = sorted(VECTORS.glob("frame_*.json"))
BAD = json.loads((VECTORS / "bad_frames.json").read_text())["cases"]


def load(path: Path) -> dict[str, Any]:
    return json.loads(path.read_text())


def frame_from_values(v: dict[str, Any]) -> Frame:
    """Build a Frame from a vector's plain values (independently of make_vectors)."""
    fighters = tuple(
        FighterFrame(f["fighter_id"], FighterState[f["state"].upper()], f["generation"],
                     np.array(f["root_position_m"]), np.array(f["local_rotations"]))
        for f in v["fighters"])
    return Frame(v["frame_id"], v["server_time_s"], TrackingStatus[v["tracking"].upper()],
                 v["head_valid"], np.array(v["head_position_m"]), np.array(v["head_rotation"]),
                 v["target_valid"], np.array(v["target_position_m"]), fighters)


def test_there_are_enough_vectors() -> None:
    names = {p.stem for p in FRAME_VECTORS}
    assert {"frame_zero_fighters", "frame_one_fighter_3_joints", "frame_two_fighters",
            "frame_head_invalid_target_valid"} <= names


@pytest.mark.parametrize("path", FRAME_VECTORS, ids=lambda p: p.stem)
def test_encode_matches_golden_bytes(path: Path) -> None:
    vector = load(path)
    assert encode_frame(frame_from_values(vector["frame"])).hex() == vector["hex"]


@pytest.mark.parametrize("path", FRAME_VECTORS, ids=lambda p: p.stem)
def test_decode_matches_golden_values(path: Path) -> None:
    vector = load(path)
    data = bytes.fromhex(vector["hex"])
    assert len(data) == vector["length"]
    assert make_vectors.frame_values(decode_frame(data)) == vector["frame"]


def test_zero_fighter_frame_written_out_by_hand() -> None:
    # Independent of struct formats: each field spelled as little-endian hex.
    expected = bytes.fromhex(
        "53505246" "0100" "0000" "2a000000" "01" "02" "0000"  # magic, v1, 0 fighters, id 42, ok
        "000000000000f83f"  # 1.5 s as float64
        "000000000000000000000000" "00000000000000000000000000000000"  # head: ignored
        "0000003f0000a0bf0000c03f")  # target (0.5, -1.25, 1.5), valid
    frame = Frame(42, 1.5, TrackingStatus.OK, False, np.zeros(3), np.zeros(4), True,
                  np.array([0.5, -1.25, 1.5]))
    assert encode_frame(frame) == expected
    back = decode_frame(expected)
    assert (back.frame_id, back.server_time_s, back.head_valid, back.target_valid) == (
        42, 1.5, False, True)
    assert back.target_position_m.tolist() == [0.5, -1.25, 1.5]


def test_fighter_block_written_out_by_hand() -> None:
    fighter = FighterFrame(5, FighterState.STRIKING, 258, np.array([0.5, 0.0, -2.0]),
                           np.array([[0.0, 0.0, 0.0, 1.0]]))
    data = encode_frame(Frame(1, 0.0, fighters=(fighter,)))
    assert data[HEADER_BYTES:].hex() == (
        "0500" "02" "00" "0201" "0100"  # id 5, striking, reserved, generation 258, 1 joint
        "0000003f" "00000000" "000000c0"  # root (0.5, 0, -2)
        "00000000" "00000000" "00000000" "0000803f")  # identity x, y, z, w


def test_committed_vectors_are_what_make_vectors_writes() -> None:
    rendered = make_vectors.render()
    committed = {p.name: p.read_text() for p in VECTORS.glob("*.json")}
    assert rendered == committed


# ---- round trips ----

def unit_quaternions(n: int, seed: int) -> np.ndarray:
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


fighter_specs = st.lists(
    st.tuples(st.integers(1, 60), st.sampled_from(list(FighterState)), st.integers(0, 0xFFFF)),
    max_size=4)
coords = st.floats(-10.0, 10.0, allow_nan=False, width=32)


@settings(max_examples=60, deadline=None)
@given(specs=fighter_specs, seed=st.integers(0, 2**32 - 1), frame_id=st.integers(0, 2**32 - 1),
       time_s=st.floats(0.0, 1e7), head=st.lists(coords, min_size=3, max_size=3),
       flags=st.tuples(st.booleans(), st.booleans()))
def test_round_trip_is_exact(specs: list[tuple[int, FighterState, int]], seed: int,
                             frame_id: int, time_s: float, head: list[float],
                             flags: tuple[bool, bool]) -> None:
    rng = np.random.default_rng(seed)
    fighters = tuple(
        FighterFrame(i * 3, state, gen, rng.uniform(-3, 3, 3), unit_quaternions(joints, seed + i))
        for i, (joints, state, gen) in enumerate(specs))
    frame = Frame(frame_id, time_s, TrackingStatus.OK, flags[0], np.array(head),
                  unit_quaternions(1, seed)[0], flags[1], rng.uniform(-3, 3, 3), fighters)
    data = encode_frame(frame)
    assert len(data) == frame.nbytes == HEADER_BYTES + sum(20 + 16 * j for j, _, _ in specs)
    back = decode_frame(data)
    assert make_vectors.frame_values(back) == make_vectors.frame_values(frame)
    assert back.server_time_s == time_s  # float64 survives bit for bit


@settings(max_examples=40, deadline=None)
@given(joints=st.integers(1, 80), seed=st.integers(0, 2**32 - 1))
def test_unit_quaternions_survive_within_float32_precision(joints: int, seed: int) -> None:
    q64 = unit_quaternions(joints, seed)
    frame = Frame(0, 0.0, fighters=(FighterFrame(0, FighterState.GUARD, 0, np.zeros(3), q64),))
    back = decode_frame(encode_frame(frame)).fighters[0].local_rotations
    assert back.dtype == np.float32 and back.shape == (joints, 4)
    np.testing.assert_allclose(back, q64, rtol=0, atol=1e-7)
    np.testing.assert_allclose(np.linalg.norm(back.astype(np.float64), axis=1), 1.0, atol=1e-6)


def test_decoded_arrays_are_views_of_the_bytes() -> None:
    data = bytes.fromhex(load(VECTORS / "frame_two_fighters.json")["hex"])
    frame = decode_frame(data)
    for f in frame.fighters:
        assert not f.local_rotations.flags.writeable  # a view of immutable bytes, no copy
        assert f.local_rotations.base is not None


# ---- bad input ----

@pytest.mark.parametrize("case", BAD, ids=lambda c: c["name"])
def test_bad_frames_raise_parse_error_naming_the_problem(case: dict[str, str]) -> None:
    with pytest.raises(ParseError, match=case["error_contains"]):
        decode_frame(bytes.fromhex(case["hex"]))


def test_wrong_version_is_unsupported_version_error() -> None:
    data = bytearray(bytes.fromhex(load(VECTORS / "frame_zero_fighters.json")["hex"]))
    struct.pack_into("<H", data, 4, 2)
    with pytest.raises(UnsupportedVersionError, match="version 2"):
        decode_frame(bytes(data))


@pytest.mark.parametrize("path", FRAME_VECTORS, ids=lambda p: p.stem)
def test_truncated_at_every_length_is_a_parse_error(path: Path) -> None:
    data = bytes.fromhex(load(path)["hex"])
    for n in range(len(data)):
        with pytest.raises(ParseError):
            decode_frame(data[:n])


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=300))
def test_random_bytes_never_raise_anything_but_parse_error(data: bytes) -> None:
    with pytest.raises(ParseError):
        decode_frame(data)


@settings(max_examples=300, deadline=None)
@given(index=st.integers(0, 10_000), value=st.integers(0, 255), cut=st.integers(0, 400))
def test_mutated_frames_decode_or_raise_parse_error(index: int, value: int, cut: int) -> None:
    data = bytearray(bytes.fromhex(load(VECTORS / "frame_two_fighters.json")["hex"]))
    data[index % len(data)] = value
    try:
        frame = decode_frame(bytes(data[: len(data) - cut % 8]))
    except ParseError:
        return
    assert len(encode_frame(frame)) == frame.nbytes  # what decodes is a valid frame


@pytest.mark.parametrize("make", [
    lambda: FighterFrame(0, FighterState.GUARD, 0, np.zeros(3), np.zeros((0, 4))),
    lambda: FighterFrame(0, FighterState.GUARD, 0, np.zeros(3), np.zeros((2, 3))),
    lambda: FighterFrame(0, FighterState.GUARD, 0, np.zeros(2), np.zeros((2, 4))),
    lambda: FighterFrame(70_000, FighterState.GUARD, 0, np.zeros(3), np.zeros((1, 4))),
    lambda: FighterFrame(0, 9, 0, np.zeros(3), np.zeros((1, 4))),  # type: ignore[arg-type]
    lambda: FighterFrame(0, FighterState.GUARD, 0, np.zeros(3), np.full((1, 4), np.nan)),
    lambda: Frame(2**32, 0.0),
    lambda: Frame(0, -0.5),
    lambda: Frame(0, 0.0, head_rotation=np.zeros(3)),
    lambda: Frame(0, 0.0, fighters=(FighterFrame(1, FighterState.GUARD, 0, np.zeros(3),
                                                 np.zeros((1, 4))),) * 2),
], ids=["no joints", "rot shape", "root shape", "id range", "state", "nan", "frame id",
        "negative time", "head shape", "duplicate ids"])
def test_invalid_dataclasses_raise_value_error(make: Any) -> None:
    with pytest.raises(ValueError):
        make()
