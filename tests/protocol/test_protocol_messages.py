"""JSON messages: committed vectors, builder/parser round trips, bad input."""

from __future__ import annotations

import contextlib
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sparring.protocol import messages as msg

VECTORS = json.loads(
    (Path(__file__).resolve().parents[2] / "protocol" / "vectors" / "messages.json").read_text())


@pytest.mark.parametrize("case", VECTORS["good"], ids=lambda c: c["name"])
def test_good_vectors_parse_and_rebuild_to_the_same_json(case: dict[str, Any]) -> None:
    parsed = msg.parse_message(case["text"])
    assert json.loads(msg.encode_message(parsed)) == case["canonical"]


@pytest.mark.parametrize("case", VECTORS["bad"], ids=lambda c: c["name"])
def test_bad_vectors_raise_parse_error_naming_the_problem(case: dict[str, str]) -> None:
    with pytest.raises(msg.ParseError, match=case["error_contains"]):
        msg.parse_message(case["text"])


def test_hello_fields_are_typed() -> None:
    hello = msg.parse_message(VECTORS["good"][1]["text"])
    assert isinstance(hello, msg.Hello)
    assert hello.protocol == 1 and hello.rate_hz == 60.0
    tall = hello.fighters[1]
    assert (tall.fighter_id, tall.character, tall.generation) == (1, "tall", 4)
    assert tall.skeleton.joint_names[2] == "LeftFist"
    assert tall.skeleton.parents.tolist() == [-1, 0, 1, 1, 0]
    assert tall.skeleton.offsets_m.shape == (5, 3)
    assert tall.skeleton.strike_joints["foot_left"] == "LeftToe"


def test_hello_of_another_version_is_unsupported_version_error() -> None:
    text = json.dumps({"type": "hello", "protocol": 2, "rate_hz": 60, "fighters": []})
    with pytest.raises(msg.UnsupportedVersionError, match="version 2"):
        msg.parse_message(text)


def test_unknown_fields_and_event_kinds_are_tolerated() -> None:
    event = msg.parse_message(
        '{"type": "event", "kind": "crowd_cheers", "t_s": 3.5, "volume": 11, "fighter": 2}')
    assert event == msg.Event("crowd_cheers", 3.5, fighter_id=2, extra={"volume": 11})


def test_event_extra_fields_round_trip() -> None:
    ev = msg.Event("contact", 2.0, fighter_id=0, order="kick-left", point_m=(0.0, 1.5, 0.5),
                   error_m=0.004, extra={"order_id": 7, "clip": "kick-high-left", "hit": True})
    assert msg.parse_message(msg.event_json(ev)) == ev


@pytest.mark.parametrize("text", [
    '{"type": "event", "kind": "tracking_ok", "t_s": true}',
    '{"type": "event", "kind": "tracking_ok", "t_s": NaN}',
    '{"type": "event", "kind": "strike_started", "t_s": 1, "fighter": 0, "order": "kick-left",'
    ' "target_m": [0, 1]}',
    '{"type": "event", "kind": "order_refused", "t_s": 1, "order": 3, "reason": "x"}',
    '{"type": "skeleton"}',
    '{"type": "skeleton", "fighter": {"id": -1, "character": "a", "generation": 0,'
    ' "skeleton": {"joints": ["a"], "parents": [-1], "offsets_m": [[0, 0, 0]]}}}',
    '{"type": "hello", "protocol": true, "rate_hz": 60, "fighters": []}',
    b"\xff\xfe",
])
def test_wrong_types_are_parse_errors(text: str | bytes) -> None:
    with pytest.raises(msg.ParseError):
        msg.parse_message(text)


@st.composite
def skeletons(draw: st.DrawFn) -> msg.Skeleton:
    n = draw(st.integers(1, 30))
    parents = [-1] + [draw(st.integers(0, i - 1)) for i in range(1, n)]
    offsets = draw(st.lists(st.lists(st.floats(-2, 2), min_size=3, max_size=3),
                            min_size=n, max_size=n))
    names = tuple(f"J{i}" for i in range(n))
    strikes = {f"s{i}": names[draw(st.integers(0, n - 1))] for i in range(draw(st.integers(0, 3)))}
    return msg.Skeleton(names, np.array(parents), np.array(offsets), strikes)


@settings(max_examples=50, deadline=None)
@given(sks=st.lists(skeletons(), max_size=3), rate_hz=st.floats(1, 240),
       gens=st.lists(st.integers(0, 0xFFFF), min_size=3, max_size=3))
def test_hello_round_trip(sks: list[msg.Skeleton], rate_hz: float, gens: list[int]) -> None:
    fighters = [msg.Fighter(i, f"c{i}", gens[i], s) for i, s in enumerate(sks)]
    back = msg.parse_message(msg.hello_json(rate_hz, fighters))
    assert isinstance(back, msg.Hello) and back.rate_hz == rate_hz
    assert len(back.fighters) == len(fighters)
    for got, want in zip(back.fighters, fighters, strict=True):
        assert (got.fighter_id, got.character, got.generation) == (
            want.fighter_id, want.character, want.generation)
        assert got.skeleton.joint_names == want.skeleton.joint_names
        assert np.array_equal(got.skeleton.parents, want.skeleton.parents)
        assert np.array_equal(got.skeleton.offsets_m, want.skeleton.offsets_m)
        assert got.skeleton.strike_joints == want.skeleton.strike_joints


@settings(max_examples=50, deadline=None)
@given(kind=st.sampled_from(msg.EVENT_KINDS), t_s=st.floats(0, 1e6),
       order=st.sampled_from(msg.ORDERS), error_m=st.floats(0, 5), fighter=st.integers(0, 9))
def test_event_round_trip(kind: str, t_s: float, order: str, error_m: float, fighter: int) -> None:
    event = msg.Event(kind, t_s, fighter, order, (0.25, 1.5, 0.75), (0.5, 1.0, 0.5), error_m,
                      "busy")
    assert msg.parse_message(msg.event_json(event)) == event


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner,
                                                                max_size=4),
    max_leaves=20)


@settings(max_examples=300, deadline=None)
@given(body=st.dictionaries(st.sampled_from(["type", "protocol", "rate_hz", "fighters", "kind",
                                             "t_s", "fighter", "order", "error_m"]),
                            json_values, max_size=6),
       kind=st.sampled_from(["hello", "skeleton", "event", "x"]))
def test_random_json_never_raises_anything_but_parse_error(body: dict[str, Any],
                                                           kind: str) -> None:
    body["type"] = kind
    with contextlib.suppress(msg.ParseError):
        msg.parse_message(json.dumps(body))


@pytest.mark.parametrize("args", [
    ((), [], np.zeros((0, 3)), {}),
    (("a", "a"), [-1, 0], np.zeros((2, 3)), {}),
    (("a", "b"), [-1, 1], np.zeros((2, 3)), {}),
    (("a", "b"), [-1, 0], np.zeros((2, 2)), {}),
    (("a",), [-1], np.zeros((1, 3)), {"fist_left": "b"}),
], ids=["empty", "duplicate names", "self parent", "offset shape", "strike joint"])
def test_invalid_skeletons_raise_value_error(args: tuple[Any, ...]) -> None:
    with pytest.raises(ValueError):
        msg.Skeleton(args[0], np.array(args[1]), args[2], args[3])
