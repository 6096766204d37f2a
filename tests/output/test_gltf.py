"""The served body as binary glTF 2.0, read back byte by byte and checked against the rules
of the Khronos validator that can be checked here: the container's lengths and padding,
buffer views inside the buffer, accessor sizes and bounds, four joints and weights per
vertex summing to 1, and a skin whose inverse bind matrices undo the skeleton's rest pose."""

from __future__ import annotations

import json
import struct
from typing import Any

import numpy as np
import pytest

from sparring.server.body import build
from sparring.server.motion import characters, kinematics
from sparring.server.output import gltf

COMPONENTS = {5121: np.uint8, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
WIDTH = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}


@pytest.fixture(scope="module")
def body() -> build.Body:
    return build.build(characters.library()["stocky"])


@pytest.fixture(scope="module")
def parsed(body: build.Body) -> tuple[dict[str, Any], bytes]:
    return read_glb(gltf.glb(body))


def read_glb(data: bytes) -> tuple[dict[str, Any], bytes]:
    """JSON and BIN of a .glb, checking the container on the way."""
    magic, version, length = struct.unpack_from("<III", data)
    assert (magic, version, length) == (0x46546C67, 2, len(data))
    json_len, json_type = struct.unpack_from("<II", data, 12)
    assert json_type == 0x4E4F534A and json_len % 4 == 0
    doc = json.loads(data[20 : 20 + json_len])
    bin_len, bin_type = struct.unpack_from("<II", data, 20 + json_len)
    assert bin_type == 0x004E4942 and bin_len % 4 == 0
    assert 28 + json_len + bin_len == len(data)
    return doc, data[28 + json_len :]


def accessor(doc: dict[str, Any], binary: bytes, index: int) -> np.ndarray:
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    dtype = np.dtype(COMPONENTS[acc["componentType"]])
    width = WIDTH[acc["type"]]
    assert view["byteOffset"] % 4 == 0 and view["byteOffset"] + view["byteLength"] <= len(binary)
    assert acc["count"] * width * dtype.itemsize <= view["byteLength"]
    start = view["byteOffset"] + acc.get("byteOffset", 0)
    return np.frombuffer(binary, dtype, acc["count"] * width, start).reshape(acc["count"], width)


def test_the_buffer_is_the_bin_chunk_and_views_fit(parsed: tuple[dict[str, Any], bytes]) -> None:
    doc, binary = parsed
    assert doc["asset"]["version"] == "2.0"
    assert doc["buffers"] == [{"byteLength": len(binary)}]
    for i in range(len(doc["accessors"])):
        accessor(doc, binary, i)  # each checks its own view and size


def test_attributes_hold_the_body(parsed: tuple[dict[str, Any], bytes], body: build.Body) -> None:
    doc, binary = parsed
    prim = doc["meshes"][0]["primitives"][0]
    attrs = {k: accessor(doc, binary, i) for k, i in prim["attributes"].items()}
    n = len(body.positions_m)
    assert {k: v.shape for k, v in attrs.items()} == {
        "POSITION": (n, 3), "NORMAL": (n, 3), "COLOR_0": (n, 3),
        "JOINTS_0": (n, 4), "WEIGHTS_0": (n, 4),
    }  # fmt: skip
    pos = doc["accessors"][prim["attributes"]["POSITION"]]
    assert pos["min"] == attrs["POSITION"].min(axis=0).tolist()  # the validator's bound rule
    assert pos["max"] == attrs["POSITION"].max(axis=0).tolist()
    np.testing.assert_allclose(np.linalg.norm(attrs["NORMAL"], axis=1), 1.0, atol=1e-5)
    assert attrs["COLOR_0"].min() >= 0 and attrs["COLOR_0"].max() <= 1
    indices = accessor(doc, binary, prim["indices"]).ravel()
    assert doc["accessors"][prim["indices"]]["componentType"] == 5123  # fewer than 65 535 vertices
    assert indices.size == body.triangles.size and indices.max() < n


def test_four_joints_and_weights_per_vertex(
    parsed: tuple[dict[str, Any], bytes], body: build.Body
) -> None:
    doc, binary = parsed
    attrs = doc["meshes"][0]["primitives"][0]["attributes"]
    joints, weights = (
        accessor(doc, binary, attrs["JOINTS_0"]),
        accessor(doc, binary, attrs["WEIGHTS_0"]),
    )
    assert joints.max() < body.skeleton.n_joints
    assert np.all(weights >= 0)
    np.testing.assert_allclose(weights.sum(axis=1, dtype=np.float32), 1.0, atol=2e-7)
    assert np.all(weights[:, :-1] >= weights[:, 1:] - 1e-7)  # the largest first
    assert np.all(joints[weights == 0] == 0)  # an empty slot points at joint 0


def test_nodes_and_skin_are_the_streams_skeleton(
    parsed: tuple[dict[str, Any], bytes], body: build.Body
) -> None:
    doc, binary = parsed
    s = body.skeleton
    nodes = doc["nodes"]
    assert [n["name"] for n in nodes[: s.n_joints]] == list(s.names)
    np.testing.assert_allclose([n["translation"] for n in nodes[: s.n_joints]], s.offsets_m)
    parent = {c: p for p, n in enumerate(nodes) for c in n.get("children", [])}
    assert [parent.get(j, -1) for j in range(s.n_joints)] == s.parents.tolist()
    assert doc["scenes"][0]["nodes"] == [0, s.n_joints] and nodes[s.n_joints]["skin"] == 0
    skin = doc["skins"][0]
    assert skin["joints"] == list(range(s.n_joints)) and skin["skeleton"] == 0
    ibm = accessor(doc, binary, skin["inverseBindMatrices"]).reshape(-1, 4, 4).transpose(0, 2, 1)
    rest = np.tile(np.eye(4), (s.n_joints, 1, 1))
    rest[:, :3, 3] = kinematics.rest_positions(s)
    np.testing.assert_allclose(ibm @ rest, np.tile(np.eye(4), (s.n_joints, 1, 1)), atol=1e-6)
    assert ibm[:, 3].tolist() == [[0.0, 0.0, 0.0, 1.0]] * s.n_joints  # affine, as the rules say


def test_extras_name_the_look_and_strike_points(
    parsed: tuple[dict[str, Any], bytes], body: build.Body
) -> None:
    extras = parsed[0]["meshes"][0]["extras"]
    assert extras["character"] == "stocky" and extras["gi"] == body.look.gi
    assert set(extras["strike_vertices"]) == {"LeftFist", "RightFist", "LeftToeTip", "RightToeTip"}
    rest = kinematics.rest_positions(body.skeleton)
    for joint, idx in extras["strike_vertices"].items():
        d = np.linalg.norm(body.positions_m[idx] - rest[body.skeleton.names.index(joint)], axis=1)
        assert len(idx) >= 5 and d.max() < 0.03, joint
