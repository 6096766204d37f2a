"""Write the protocol test vectors in protocol/vectors/.

Run: ``python -m sparring.protocol.make_vectors``.

The vectors are the contract between the Python codec and every other decoder (the JavaScript
one in clients/web/src/protocol.js, native render nodes): exact bytes as hex, the decoded
values, a field-by-field annotation to check by hand, bad inputs with the word their error
must contain, and JSON messages. Values are exact in float32 (0.5, -1.25, ...) on purpose.
Tests compare the codecs with the committed files, and check this script still writes them.
"""

from __future__ import annotations

import json
import math
import struct
import sys
from pathlib import Path
from typing import Any

import numpy as np

from sparring.protocol import messages as msg
from sparring.protocol.frame import (
    FIGHTER_HEADER_BYTES,
    HEADER_BYTES,
    FighterFrame,
    FighterState,
    Frame,
    TrackingStatus,
    encode_frame,
)

VECTORS_DIR = Path(__file__).with_name("vectors")
IDENT = (0.0, 0.0, 0.0, 1.0)  # identity quaternion x, y, z, w
HALF = (0.5, 0.5, 0.5, 0.5)  # 120 degrees about (1, 1, 1)/sqrt(3): exact in float32
X180 = (1.0, 0.0, 0.0, 0.0)  # 180 degrees about +X
Y_NEG180 = (0.0, -1.0, 0.0, 0.0)
HEADER_FIELDS = [(0, 4, "magic"), (4, 2, "version u16"), (6, 2, "fighter count u16"),
                 (8, 4, "frame id u32"), (12, 1, "tracking u8"), (13, 1, "flags u8"),
                 (14, 2, "reserved u16"), (16, 8, "server time f64"),
                 (24, 12, "head position f32x3"), (36, 16, "head rotation f32x4 xyzw"),
                 (52, 12, "target position f32x3")]
FIGHTER_FIELDS = [(0, 2, "fighter id u16"), (2, 1, "state u8"), (3, 1, "reserved u8"),
                  (4, 2, "generation u16"), (6, 2, "joint count u16"),
                  (8, 12, "root position f32x3")]


def _fighter(fid: int, state: FighterState, gen: int, root: tuple[float, ...],
             rots: list[tuple[float, ...]]) -> FighterFrame:
    return FighterFrame(fid, state, gen, np.array(root), np.array(rots))


def frame_cases() -> dict[str, tuple[str, Frame]]:
    """name -> (description, frame) for every good vector."""
    return {
        "zero_fighters": ("no fighters, tracking lost, head and target invalid", Frame(0, 0.0)),
        "one_fighter_3_joints": ("one fighter in guard with 3 joints, head valid", Frame(
            1, 0.015625, TrackingStatus.OK, True, np.array([0.5, 1.75, -0.25]), np.array(HALF),
            fighters=(_fighter(0, FighterState.GUARD, 0, (0.0, 0.0, 2.0), [IDENT, HALF, X180]),))),
        "two_fighters": ("two fighters with 2 and 4 joints, different states and generations",
                         Frame(120, 2.0, TrackingStatus.OK, True, np.array([0.0, 1.5, 0.0]),
                               np.array(IDENT), fighters=(
            _fighter(0, FighterState.MOVING, 3, (-0.5, 0.0, 1.25), [Y_NEG180, IDENT]),
            _fighter(7, FighterState.RETRACTING, 1, (1.0, 0.0, 2.5), [IDENT, X180, HALF, IDENT])))),
        "head_invalid_target_valid": ("tracking lost mid-strike: head invalid, target valid",
                                      Frame(600, 10.25, TrackingStatus.LOST, False,
                                            target_valid=True,
                                            target_position_m=np.array([0.25, 1.5, 0.75]),
                                            fighters=(_fighter(1, FighterState.STRIKING, 2,
                                                               (0.0, 0.0, 1.0), [X180]),))),
        "limits": ("largest ids, generation and a long uptime; holding state", Frame(
            0xFFFFFFFF, 86400.5, TrackingStatus.OK, True, np.array([-1.25, 2.0, 3.5]),
            np.array(Y_NEG180), True, np.array([-1.25, 1.0, 3.0]),
            fighters=(_fighter(0xFFFF, FighterState.HOLDING, 0xFFFF, (-1.5, 0.0, -1.5),
                               [HALF, HALF]),))),
    }


def frame_values(frame: Frame) -> dict[str, Any]:
    """The decoded values as plain JSON (names match the Python fields and the JS objects)."""
    return {
        "frame_id": frame.frame_id, "server_time_s": frame.server_time_s,
        "tracking": frame.tracking.name.lower(), "head_valid": frame.head_valid,
        "head_position_m": frame.head_position_m.tolist(),
        "head_rotation": frame.head_rotation.tolist(), "target_valid": frame.target_valid,
        "target_position_m": frame.target_position_m.tolist(),
        "fighters": [{"fighter_id": f.fighter_id, "state": f.state.name.lower(),
                      "generation": f.generation, "joint_count": f.joint_count,
                      "root_position_m": f.root_position_m.tolist(),
                      "local_rotations": f.local_rotations.tolist()} for f in frame.fighters],
    }


def annotate(data: bytes, frame: Frame) -> list[str]:
    """'offset field hex' lines, to check the bytes by hand."""
    lines = [f"{o:4d} {name}: {data[o:o + n].hex()}" for o, n, name in HEADER_FIELDS]
    offset = HEADER_BYTES
    for i, f in enumerate(frame.fighters):
        lines += [f"{offset + o:4d} fighter {i} {name}: {data[offset + o:offset + o + n].hex()}"
                  for o, n, name in FIGHTER_FIELDS]
        for j in range(f.joint_count):
            o = offset + FIGHTER_HEADER_BYTES + 16 * j
            lines.append(f"{o:4d} fighter {i} joint {j} rotation xyzw: {data[o:o + 16].hex()}")
        offset += f.nbytes
    return lines


def _patch(data: bytes, offset: int, fmt: str, *values: Any) -> bytes:
    buf = bytearray(data)
    struct.pack_into(fmt, buf, offset, *values)
    return bytes(buf)


def bad_frames() -> list[dict[str, str]]:
    """Inputs every decoder must reject, with a word its error message must contain."""
    one = encode_frame(frame_cases()["one_fighter_3_joints"][1])
    two = encode_frame(frame_cases()["two_fighters"][1])
    f0 = HEADER_BYTES  # first fighter block
    cases: list[tuple[str, bytes, str]] = [
        ("empty", b"", "truncated"),
        ("header cut at 40 bytes", one[:40], "truncated"),
        ("fighter block cut in its header", one[:f0 + 10], "truncated"),
        ("last joint cut short", one[:-1], "joint count"),
        ("wrong magic", b"XPRF" + one[4:], "magic"),
        ("garbage", bytes(range(7, 107)), "magic"),
        ("version 2", _patch(one, 4, "<H", 2), "version"),
        ("version 0", _patch(one, 4, "<H", 0), "version"),
        ("fighter count lies (5 announced, 1 sent)", _patch(one, 6, "<H", 5), "fighter count"),
        ("fighter count too small leaves trailing bytes", _patch(two, 6, "<H", 1), "trailing"),
        ("joint count lies (100 announced, 3 sent)", _patch(one, f0 + 6, "<H", 100),
         "joint count"),
        ("joint count zero", _patch(one, f0 + 6, "<H", 0), "joint count"),
        ("trailing byte", one + b"\x00", "trailing"),
        ("unknown state code 9", _patch(one, f0 + 2, "<B", 9), "state"),
        ("unknown tracking status 7", _patch(one, 12, "<B", 7), "tracking"),
        ("reserved flag bit set", _patch(one, 13, "<B", 0x05), "reserved"),
        ("reserved header field set", _patch(one, 14, "<H", 1), "reserved"),
        ("reserved fighter byte set", _patch(one, f0 + 3, "<B", 1), "reserved"),
        ("NaN in a rotation", _patch(one, f0 + 20, "<f", math.nan), "non-finite"),
        ("infinite head position", _patch(one, 24, "<f", math.inf), "non-finite"),
        ("negative server time", _patch(one, 16, "<d", -1.0), "time"),
        ("duplicate fighter ids", _patch(two, f0 + FIGHTER_HEADER_BYTES + 2 * 16, "<H", 0),
         "duplicate"),
    ]
    return [{"name": n, "hex": b.hex(), "error_contains": e} for n, b, e in cases]


def _skeleton(n: int) -> msg.Skeleton:
    names = ("Hips", "Spine", "LeftFist", "RightFist", "LeftToe")[:n]
    offsets = [[0.0, 1.0, 0.0], [0.0, 0.25, 0.0], [0.5, 0.5, 0.0], [-0.5, 0.5, 0.0],
               [0.125, -1.0, 0.25]][:n]
    strikes = {k: v for k, v in (("fist_left", "LeftFist"), ("fist_right", "RightFist"),
                                 ("foot_left", "LeftToe")) if v in names}
    return msg.Skeleton(names, np.array([-1, 0, 1, 1, 0][:n]), np.array(offsets), strikes)


def good_messages() -> list[tuple[str, str]]:
    """(name, text) of valid JSON messages, as the Python builders write them."""
    f0 = msg.Fighter(0, "default", 0, _skeleton(3))
    f1 = msg.Fighter(1, "tall", 4, _skeleton(5))
    E = msg.Event
    return [
        ("hello, no fighters", msg.hello_json(60.0, [])),
        ("hello, two fighters", msg.hello_json(60.0, [f0, f1])),
        ("skeleton change", msg.skeleton_json(msg.Fighter(0, "tall", 1, _skeleton(5)))),
        ("strike started", msg.event_json(E("strike_started", 12.5, 0, "kick-left",
                                            target_m=(0.25, 1.5, 0.75)))),
        ("contact", msg.event_json(E("contact", 13.0, 0, "kick-left", point_m=(0.25, 1.5, 0.5),
                                     error_m=0.25))),
        ("order refused", msg.event_json(E("order_refused", 13.25, order="punch-right",
                                           reason="a strike is already running"))),
        ("tracking lost", msg.event_json(E("tracking_lost", 20.0))),
        ("tracking ok", msg.event_json(E("tracking_ok", 21.5))),
    ]


def _hello_with(**changes: Any) -> str:
    body = json.loads(msg.hello_json(60.0, [msg.Fighter(0, "default", 0, _skeleton(3))]))
    skel = body["fighters"][0]["skeleton"]
    for key, value in changes.items():
        (skel if key in skel else body)[key] = value
    return json.dumps(body)


def bad_messages() -> list[dict[str, str]]:
    """JSON texts every parser must reject, with a word its error message must contain."""
    ev = '{"type": "event", "kind": "contact", "t_s": 1.0, "fighter": 0, "order": "%s", ' \
         '"point_m": [0, 1, 0], "error_m": %s}'
    cases = [
        ("not JSON", "{type: hello", "JSON"),
        ("array", "[1, 2]", "object"),
        ("unknown type", '{"type": "pose"}', "type"),
        ("hello protocol 2", _hello_with(protocol=2), "version"),
        ("hello without protocol", '{"type": "hello", "rate_hz": 60, "fighters": []}',
         "protocol"),
        ("parent after child", _hello_with(parents=[-1, 2, 0]), "parent"),
        ("two roots", _hello_with(parents=[-1, -1, 1]), "parent"),
        ("offsets count wrong", _hello_with(offsets_m=[[0, 0, 0]]), "offsets_m"),
        ("strike joint unknown", _hello_with(strike_joints={"fist_left": "Nope"}), "strike"),
        ("rate zero", _hello_with(rate_hz=0), "rate_hz"),
        ("event missing fields", '{"type": "event", "kind": "contact", "t_s": 1.0}', "missing"),
        ("event bad order", ev % ("kick-up", "0.5"), "order"),
        ("event negative error", ev % ("kick-left", "-0.5"), "error_m"),
    ]
    return [{"name": n, "text": t, "error_contains": e} for n, t, e in cases]


def render() -> dict[str, str]:
    """file name -> exact file text of every vector file."""
    files: dict[str, Any] = {}
    for name, (description, frame) in frame_cases().items():
        data = encode_frame(frame)
        body = {"name": name, "description": description, "length": len(data), "hex": data.hex(),
                "frame": frame_values(frame), "annotated": annotate(data, frame)}
        files[f"frame_{name}.json"] = body
    files["bad_frames.json"] = {"cases": bad_frames()}
    files["messages.json"] = {
        "good": [{"name": n, "text": t, "canonical": json.loads(t)} for n, t in good_messages()],
        "bad": bad_messages(),
    }
    return {name: json.dumps(body, indent=1) + "\n" for name, body in files.items()}


def main() -> int:
    VECTORS_DIR.mkdir(exist_ok=True)
    for name, text in render().items():
        (VECTORS_DIR / name).write_text(text)
    sys.stdout.write(f"wrote {len(render())} files to {VECTORS_DIR}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
