"""OSC messages -> typed samples and commands (pure: address and arguments in, values out).

python-osc decodes the bytes into an address and a list of Python values; these functions
check them and build PoseSample / OrderCommand / CharacterCommand, raising ParseError for
anything else. The UDP server (osc_server.py) only routes messages here.

Addresses understood:

    /tracker/<body>/pose x y z qx qy qz qw
        Metres and a unit quaternion, in the bridge's frame (mapped by a Calibration, default
        identity). Many bridges (and some VR SDKs) put w first: configure quat_order="wxyz"
        and the arguments are read as x y z qw qx qy qz. Numbers may be f, d, i or h.
    /dtrack/6d <id> <x_mm> <y_mm> <z_mm> <b0> ... <b8>
        ART-style: millimetres and DTrack's 3x3 rotation matrix stored column by column
        (b0 b1 b2 is the first column), in the DTrack room frame (default calibration
        "dtrack-room"). <id> is mapped to a body name by configuration.
    /fighter/order <order>        one of kick-left kick-right punch-left punch-right
    /fighter/character <name>     a character name ([A-Za-z0-9_-], at most 64 characters)
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from typing import Literal

import numpy as np

from sparring.server.input.calibration import DTRACK_ROOM, IDENTITY, Calibration
from sparring.server.input.checks import (
    MAX_ABS_M,
    position_problem,
    rotation_problem,
    unit_quaternion,
)
from sparring.server.input.rotations import matrix_to_quat
from sparring.server.input.samples import ORDERS, CharacterCommand, OrderCommand, PoseSample

QuatOrder = Literal["xyzw", "wxyz"]

POSE_ADDRESS_PATTERN = "/tracker/*/pose"
DTRACK_6D_ADDRESS = "/dtrack/6d"
ORDER_ADDRESS = "/fighter/order"
CHARACTER_ADDRESS = "/fighter/character"

_BODY = re.compile(r"/tracker/([A-Za-z0-9_-]{1,32})/pose")
_CHARACTER = re.compile(r"[A-Za-z0-9_-]{1,64}")
# OSC address-pattern characters: a sender may use them to hit several handlers at once,
# which we never want for poses or commands.
_PATTERN_CHARS = frozenset("*?[]{}!,# ")


class ParseError(ValueError):
    """The OSC message is not a valid pose or command; the message says why."""


def has_pattern(address: str) -> bool:
    """True if the address uses OSC pattern characters (wildcards, ranges, lists)."""
    return not _PATTERN_CHARS.isdisjoint(address)


def pose_body(address: str) -> str:
    """The body name in /tracker/<body>/pose; ParseError for any other shape."""
    match = _BODY.fullmatch(address)
    if match is None:
        raise ParseError(f"bad pose address {address[:80]!r}")
    return match.group(1)


def _numbers(args: Sequence[object], count: int, what: str) -> list[float]:
    if len(args) != count:
        raise ParseError(f"{what} needs {count} arguments, got {len(args)}")
    if not all(type(a) is float or (type(a) is int) for a in args):  # bool is not a number
        raise ParseError(f"{what} arguments must be numbers")
    return [float(a) for a in args]  # type: ignore[arg-type]


def pose_values(
    args: Sequence[object], quat_order: QuatOrder = "xyzw"
) -> tuple[list[float], tuple[float, ...]]:
    """Pose arguments -> (position [x, y, z], unit quaternion (x, y, z, w)); ParseError if bad."""
    values = _numbers(args, 7, "pose")
    pos, quat = values[:3], values[3:]
    if quat_order == "wxyz":
        quat = quat[1:] + quat[:1]
    problem = position_problem(pos)
    if problem is not None:
        raise ParseError(f"pose position: {problem}")
    unit = unit_quaternion(quat)
    if unit is None:
        raise ParseError("pose quaternion is zero, non-finite or far from unit length")
    return pos, unit


def parse_pose(
    address: str,
    args: Sequence[object],
    *,
    t_s: float,
    source: str,
    quat_order: QuatOrder = "xyzw",
    calibration: Calibration = IDENTITY,
) -> PoseSample:
    """A /tracker/<body>/pose message -> PoseSample in the world frame."""
    body = pose_body(address)
    pos, quat = pose_values(args, quat_order)
    world_pos = calibration.positions(pos)
    if position_problem(world_pos.tolist()) is not None:
        raise ParseError("pose position out of range after calibration")
    return PoseSample(body, t_s, world_pos, calibration.quaternions(quat), source)


def parse_dtrack6d(
    args: Sequence[object],
    *,
    t_s: float,
    source: str,
    body_names: Mapping[int, str],
    calibration: Calibration = DTRACK_ROOM,
) -> PoseSample:
    """A /dtrack/6d message -> PoseSample; ParseError if malformed or the id is not configured."""
    if len(args) != 13:
        raise ParseError(f"/dtrack/6d needs 13 arguments, got {len(args)}")
    body_id = args[0]
    if isinstance(body_id, float) and body_id.is_integer():
        body_id = int(body_id)  # bridges that send every argument as a float
    if not isinstance(body_id, int) or isinstance(body_id, bool):
        raise ParseError("/dtrack/6d id must be an integer")
    if body_id not in body_names:
        raise ParseError(f"/dtrack/6d id {body_id} is not a configured body")
    values = _numbers(args[1:], 12, "/dtrack/6d")
    problem = position_problem(values[:3], max_abs=MAX_ABS_M / calibration.scale)
    if problem is not None:
        raise ParseError(f"/dtrack/6d position: {problem}")
    problem = rotation_problem(values[3:])
    if problem is not None:
        raise ParseError(f"/dtrack/6d matrix: {problem}")
    rot = np.array(values[3:], dtype=np.float64).reshape(3, 3).T  # stored column by column
    world_pos = calibration.positions(values[:3])
    if position_problem(world_pos.tolist()) is not None:
        raise ParseError("/dtrack/6d position out of range after calibration")
    quat = matrix_to_quat(calibration.rotations(rot))
    return PoseSample(body_names[body_id], t_s, world_pos, quat, source)


def _one_string(args: Sequence[object], what: str) -> str:
    if len(args) != 1 or not isinstance(args[0], str):
        raise ParseError(f"{what} needs exactly one string argument")
    return args[0]


def parse_order(args: Sequence[object], *, source: str) -> OrderCommand:
    """A /fighter/order message -> OrderCommand; ParseError for an unknown order."""
    order = _one_string(args, "/fighter/order")
    if order not in ORDERS:
        raise ParseError(f"unknown order {order[:40]!r}")
    return OrderCommand(order, source)


def parse_character(args: Sequence[object], *, source: str) -> CharacterCommand:
    """A /fighter/character message -> CharacterCommand; ParseError for a malformed name."""
    name = _one_string(args, "/fighter/character")
    if _CHARACTER.fullmatch(name) is None:
        raise ParseError(f"bad character name {name[:40]!r}")
    return CharacterCommand(name, source)
