"""strictjson: finite numbers only, the path to the first one that is not."""

from __future__ import annotations

import json

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sparring.server.output import strictjson


@pytest.mark.parametrize(
    ("text", "path", "literal"),
    [
        ("NaN", (), "NaN"),
        ("[1, 2, Infinity]", (2,), "Infinity"),
        ('{"a": {"b": [0, -Infinity]}}', ("a", "b", 1), "-Infinity"),
        ('{"fighter": 1e400}', ("fighter",), "1e400"),
        ('{"x": -1E+999, "y": NaN}', ("x",), "-1E+999"),  # the first one in the text
        ('[{"k": 1}, {"k": 2.5e308}]', (1, "k"), "2.5e308"),
    ],
)
def test_the_first_non_finite_number_is_named_by_its_path(
    text: str, path: tuple[object, ...], literal: str
) -> None:
    with pytest.raises(strictjson.ParseError) as info:
        strictjson.loads(text)
    assert info.value.path == path and info.value.text == literal
    assert literal in str(info.value)
    assert strictjson.non_finite(text) is not None


def test_malformed_json_is_still_a_json_error_and_not_a_non_finite_one() -> None:
    with pytest.raises(json.JSONDecodeError):
        strictjson.loads('{"a": ')
    assert strictjson.non_finite('{"a": ') is None
    assert strictjson.non_finite(b"") is None
    assert strictjson.non_finite("[" * 100_000) is None


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=10),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=5), inner),
    max_leaves=20,
)  # fmt: skip


@given(json_values)
def test_finite_documents_read_as_json_does(value: object) -> None:
    text = json.dumps(value)
    assert strictjson.loads(text) == json.loads(text)
