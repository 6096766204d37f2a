"""A skinned body as binary glTF 2.0 (``.glb``): one file any glTF tool or CAVE node loads.

Layout: one node per skeleton joint (named as the stream's joints, in the same order,
translation = the joint's rest offset, no rotation), the root joint and a ``body`` node at
the scene's top, one skin over every joint, one mesh primitive with ``POSITION``,
``NORMAL``, ``COLOR_0`` (linear RGB), ``JOINTS_0`` (unsigned short) and ``WEIGHTS_0``
(float), and one rough cloth material. The mesh's ``extras`` carry what the viewer needs
besides: the character, its gi and belt colours and each strike point's vertex indices.
Everything follows the specification's alignment rules: chunks and buffer views on 4-byte
boundaries, accessor ``min``/``max`` on positions, indices as unsigned int only when
unsigned short cannot hold them.
"""

from __future__ import annotations

import json
import struct
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sparring.server.body.build import Body

GLB_MAGIC = 0x46546C67  # "glTF"
JSON_CHUNK, BIN_CHUNK = 0x4E4F534A, 0x004E4942
FLOAT, USHORT, UINT = 5126, 5123, 5125
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
_TYPES = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4", 16: "MAT4"}


class _Buffer:
    """The binary chunk, grown one buffer view (and its accessor) at a time."""

    def __init__(self) -> None:
        self.data = bytearray()
        self.views: list[dict[str, Any]] = []
        self.accessors: list[dict[str, Any]] = []

    def add(
        self, array: NDArray[Any], component: int, target: int | None, bounds: bool = False
    ) -> int:
        flat = array.reshape(len(array), -1)
        view: dict[str, Any] = {
            "buffer": 0, "byteOffset": len(self.data), "byteLength": flat.nbytes,
        }  # fmt: skip
        if target is not None:
            view["target"] = target
        self.data += flat.tobytes()
        self.data += bytes(-len(self.data) % 4)
        self.views.append(view)
        accessor: dict[str, Any] = {
            "bufferView": len(self.views) - 1, "componentType": component,
            "count": len(flat), "type": _TYPES[flat.shape[1]],
        }  # fmt: skip
        if bounds:
            accessor["min"] = flat.min(axis=0).tolist()
            accessor["max"] = flat.max(axis=0).tolist()
        self.accessors.append(accessor)
        return len(self.accessors) - 1


def document(body: Body) -> tuple[dict[str, Any], bytes]:
    """The glTF JSON and its binary buffer."""
    buf = _Buffer()
    f32 = np.float32
    indices_type = USHORT if len(body.positions_m) < 65535 else UINT
    attributes = {
        "POSITION": buf.add(body.positions_m.astype(f32), FLOAT, ARRAY_BUFFER, bounds=True),
        "NORMAL": buf.add(body.normals.astype(f32), FLOAT, ARRAY_BUFFER),
        "COLOR_0": buf.add(body.colours.astype(f32), FLOAT, ARRAY_BUFFER),
        "JOINTS_0": buf.add(body.joints.astype(np.uint16), USHORT, ARRAY_BUFFER),
        "WEIGHTS_0": buf.add(body.weights.astype(f32), FLOAT, ARRAY_BUFFER),
    }
    index_dtype = np.uint16 if indices_type == USHORT else np.uint32
    indices = buf.add(body.triangles.reshape(-1, 1).astype(index_dtype), indices_type,
                      ELEMENT_ARRAY_BUFFER, bounds=True)  # fmt: skip
    # glTF matrices are column-major: numpy's row-major (J, 4, 4) transposed per joint.
    ibm = buf.add(body.inverse_bind.transpose(0, 2, 1).reshape(-1, 16).astype(f32), FLOAT, None)
    doc = {
        "asset": {"version": "2.0", "generator": "sparring body"},
        "scene": 0,
        "scenes": [{"name": body.name, "nodes": [0, body.skeleton.n_joints]}],
        "nodes": _nodes(body),
        "skins": [{"name": body.name, "joints": list(range(body.skeleton.n_joints)),
                   "inverseBindMatrices": ibm, "skeleton": 0}],
        "meshes": [{"name": body.name, "extras": _extras(body), "primitives": [
            {"attributes": attributes, "indices": indices, "material": 0, "mode": 4}]}],
        "materials": [{"name": "cloth", "pbrMetallicRoughness": {
            "baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0,
            "roughnessFactor": 0.78}}],
        "accessors": buf.accessors,
        "bufferViews": buf.views,
        "buffers": [{"byteLength": len(buf.data)}],
    }  # fmt: skip
    return doc, bytes(buf.data)


def _nodes(body: Body) -> list[dict[str, Any]]:
    s = body.skeleton
    nodes: list[dict[str, Any]] = [
        {"name": name, "translation": s.offsets_m[j].tolist()} for j, name in enumerate(s.names)
    ]
    for j in range(1, s.n_joints):
        nodes[int(s.parents[j])].setdefault("children", []).append(j)
    nodes.append({"name": "body", "mesh": 0, "skin": 0})
    return nodes


def _extras(body: Body) -> dict[str, Any]:
    return {
        "character": body.name,
        "gi": body.look.gi,
        "belt": body.look.belt,
        "strike_vertices": {k: v.tolist() for k, v in body.strike_vertices.items()},
    }


def glb(body: Body) -> bytes:
    """The body as one ``.glb`` file: header, JSON chunk (space-padded), BIN chunk."""
    doc, binary = document(body)
    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    total = 12 + 8 + len(text) + 8 + len(binary)
    return b"".join((
        struct.pack("<III", GLB_MAGIC, 2, total),
        struct.pack("<II", len(text), JSON_CHUNK), text,
        struct.pack("<II", len(binary), BIN_CHUNK), binary,
    ))  # fmt: skip
