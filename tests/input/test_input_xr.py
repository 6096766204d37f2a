"""The headset tracker's messages (server/input/xr.py) and its edge (xr_input.py): golden
texts, every refusal with the reason it is counted under, and samples stamped and named."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sparring.server.input import xr
from sparring.server.input.rejects import RejectCounter
from sparring.server.input.samples import PoseSample
from sparring.server.input.xr_input import XrInput

# A page's message as JSON.stringify writes it: half a turn about Y is (0, 1, 0, 0).
GOLDEN = (
    '{"type":"pose","t_ms":1734000000123.5,"bodies":['
    '{"name":"head","p":[0.25,1.6,1],"q":[0,1,0,0]},'
    '{"name":"hand_left","p":[0.5,1.25,0.75],"q":[0,0,0,1]},'
    '{"name":"hand_right","p":[-0.5,1.25,0.75],"q":[0.6,0,0,0.8]}]}'
)
HEAD = {"name": "head", "p": [0.0, 1.6, 1.0], "q": [0.0, 0.0, 0.0, 1.0]}


def pose(bodies: object = None, **fields: object) -> str:
    msg: dict[str, object] = {"type": "pose", "t_ms": 1000.0, "bodies": bodies or [HEAD]}
    return json.dumps({**msg, **fields})


def test_the_golden_message_parses_to_its_three_bodies() -> None:
    parsed = xr.parse_message(GOLDEN)
    assert isinstance(parsed, xr.Poses)
    assert parsed.t_ms == 1734000000123.5
    assert parsed.bodies == (
        xr.Body("head", (0.25, 1.6, 1.0), (0.0, 1.0, 0.0, 0.0)),
        xr.Body("hand_left", (0.5, 1.25, 0.75), (0.0, 0.0, 0.0, 1.0)),
        xr.Body("hand_right", (-0.5, 1.25, 0.75), (0.6, 0.0, 0.0, 0.8)),
    )
    assert xr.parse_message(xr.pose_json(parsed.t_ms, parsed.bodies)) == parsed


def test_an_auth_message_carries_its_token_whatever_it_is() -> None:
    assert xr.parse_message('{"type": "auth", "token": "abc"}') == xr.Auth("abc")
    assert xr.parse_message('{"type": "auth"}') == xr.Auth(None)


def test_a_near_unit_quaternion_is_normalised() -> None:
    parsed = xr.parse_message(pose([{**HEAD, "q": [0.0, 0.0, 0.0, 1.015]}]))
    assert isinstance(parsed, xr.Poses) and parsed.bodies[0].quat == (0.0, 0.0, 0.0, 1.0)


def test_unknown_fields_are_ignored() -> None:
    parsed = xr.parse_message(pose([{**HEAD, "v": [1, 2, 3]}], fps=90))
    assert isinstance(parsed, xr.Poses) and parsed.bodies[0].name == "head"


FOUR = [HEAD, {**HEAD, "name": "hand_left"}, {**HEAD, "name": "hand_right"}, HEAD]
BAD = [
    (None, "binary-message", "JSON text"),
    ("x" * (xr.MAX_MESSAGE_CHARS + 1), "oversize", "over 2048"),
    ("{", "bad-json", "JSON object"),
    ("[1, 2]", "bad-json", "JSON object"),
    ('{"type": "pose", "t_ms": NaN, "bodies": []}', "non-finite", "t_ms: NaN"),
    (pose([{**HEAD, "p": [0, 1.5, 0]}]).replace("1.5", "1e400"), "non-finite", "p.1: 1e400"),
    ('{"type": "hello"}', "unknown-type", "'hello'"),
    ('{"bodies": []}', "unknown-type", "None"),
    (pose(t_ms="soon"), "bad-time", "t_ms"),
    (pose(t_ms=-1), "bad-time", "t_ms"),
    (pose(t_ms=True), "bad-time", "t_ms"),
    (pose(bodies="head"), "bad-bodies", "non-empty list"),
    ('{"type": "pose", "t_ms": 1, "bodies": []}', "bad-bodies", "non-empty list"),
    (pose(["head"]), "bad-bodies", "bodies[0] must be an object"),
    (pose(FOUR), "too-many-bodies", "at most 3 bodies, got 4"),
    (pose([{**HEAD, "name": "foot_left"}]), "unknown-body", "'foot_left'"),
    (pose([{**HEAD, "name": 3}]), "unknown-body", "bodies[0].name 3"),
    (pose([HEAD, HEAD]), "duplicate-body", "once per message"),
    (pose([{**HEAD, "p": [0, 1]}]), "bad-position", "3 numbers"),
    (pose([{**HEAD, "p": [0, "1", 0]}]), "bad-position", "3 numbers"),
    (pose([{**HEAD, "p": [0, None, 0]}]), "bad-position", "3 numbers"),  # NaN in JSON.stringify
    (pose([{**HEAD, "p": [0, 1, 2e4]}]), "bad-position", "beyond"),
    (pose([{**HEAD, "q": [0, 0, 1]}]), "bad-quaternion", "4 numbers"),
    (pose([{**HEAD, "q": [0, 0, 0, 0]}]), "bad-quaternion", "not a unit quaternion"),
    (pose([{**HEAD, "q": [0, 0, 0, 1.05]}]), "bad-quaternion", "not a unit quaternion"),
    (pose([{**HEAD, "q": [0, 0, False, 1]}]), "bad-quaternion", "4 numbers"),
    ("[" * 2000, "bad-json", "JSON object"),  # deeper than the interpreter's recursion limit
]


@pytest.mark.parametrize(("text", "reason", "words"), BAD)
def test_bad_messages_name_what_was_wrong(text: str | None, reason: str, words: str) -> None:
    with pytest.raises(xr.ParseError) as info:
        xr.parse_message(text)
    assert info.value.reason == reason
    assert words in str(info.value)


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner),
    max_leaves=16,
)


@settings(max_examples=300, deadline=None)
@given(doc=json_values, bodies=st.lists(json_values, max_size=4))
def test_anything_else_is_parsed_or_refused_with_a_parse_error(doc: object, bodies: list) -> None:
    for text in (json.dumps(doc), pose(bodies) if bodies else pose()):
        try:
            parsed = xr.parse_message(text)
        except xr.ParseError as exc:
            assert exc.reason and str(exc)
            continue
        if isinstance(parsed, xr.Poses):
            for b in parsed.bodies:
                assert math.isclose(math.fsum(v * v for v in b.quat), 1.0, rel_tol=1e-9)


def test_samples_are_stamped_with_the_arrival_and_the_frame_time_and_named() -> None:
    parsed = xr.parse_message(GOLDEN)
    assert isinstance(parsed, xr.Poses)
    head, left, right = xr.samples(parsed, 12.5, {"head": "glasses"})
    assert (head.body, left.body, right.body) == ("glasses", "hand_left", "hand_right")
    assert {s.source for s in (head, left, right)} == {"xr"}
    assert head.t_s == 12.5 and head.tracker_time_s == pytest.approx(1734000000.1235)
    np.testing.assert_array_equal(head.pos_m, [0.25, 1.6, 1.0])
    np.testing.assert_array_equal(right.quat, [0.6, 0.0, 0.0, 0.8])


def _edge(head_body: str = "head") -> tuple[XrInput, list[PoseSample], RejectCounter]:
    got: list[PoseSample] = []
    rejects = RejectCounter()
    edge = XrInput(got.append, rejects, head_body=head_body, clock=lambda: 7.0)
    return edge, got, rejects


def test_the_edge_enqueues_good_messages_and_counts_bad_ones() -> None:
    edge, got, rejects = _edge("glasses")
    assert edge.message(GOLDEN) is None
    error = edge.message(pose([{**HEAD, "name": "tail"}]))
    assert error is not None and error.reason == "unknown-body"
    unexpected = edge.message('{"type": "auth", "token": "again"}')
    assert unexpected is not None and unexpected.reason == "unexpected-auth"
    assert [s.body for s in got] == ["glasses", "hand_left", "hand_right"]
    assert {s.t_s for s in got} == {7.0}
    assert rejects.snapshot() == {"xr": {"unknown-body": 1, "unexpected-auth": 1}}
    summary = edge.stats.summary(9.0)
    assert (summary["packets"], summary["rejected"], summary["last_packet_age_s"]) == (3, 2, 2.0)


def test_one_tracker_at_a_time_the_newest_takes_over() -> None:
    edge, _, _ = _edge()
    first, second = object(), object()
    assert not edge.stats.connected
    edge.take_over(first)
    edge.take_over(second)
    assert edge.tracker is second and edge.stats.connected
    edge.release(first)  # the replaced one closing leaves the new one the tracker
    assert edge.tracker is second and edge.stats.connected
    edge.release(second)
    assert edge.tracker is None and not edge.stats.connected
