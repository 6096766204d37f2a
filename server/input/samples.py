"""Typed values that leave the input edge: tracked poses, marker clouds and operator commands.

Every input edge (OSC, DTrack, VRPN) turns bytes into these, already in the world frame
(right-handed, metres, Y up; quaternions x, y, z, w) and stamped with the server's monotonic
arrival time. Arrays are float64, copied and made read-only so a sample can be shared
between consumers without defensive copies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from sparring.protocol.messages import ORDERS

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


def _frozen_array(
    value: object, dtype: type, shape: tuple[int | None, ...], name: str
) -> npt.NDArray[np.generic]:
    """A read-only copy of value with the given dtype; ValueError unless its shape fits.

    None in shape is a free axis length.
    """
    array: npt.NDArray[np.generic] = np.array(value, dtype=dtype)
    if array.ndim != len(shape) or any(
        want is not None and got != want for got, want in zip(array.shape, shape, strict=True)
    ):
        raise ValueError(f"{name} must have shape {shape}, got {array.shape}")
    array.flags.writeable = False
    return array


@dataclass(frozen=True, eq=False)
class PoseSample:
    """One tracked rigid body pose in the world frame.

    body: the configured body name ("head", ...). t_s: server monotonic time of arrival (s).
    pos_m: (3,) world position in metres. quat: (4,) unit quaternion x, y, z, w, world frame.
    source: which edge produced it ("osc", "dtrack", "vrpn"). tracker_time_s: the tracker's own
    timestamp in seconds (its clock, not the server's) when the wire carries one, else None.
    """

    body: str
    t_s: float
    pos_m: FloatArray
    quat: FloatArray
    source: str
    tracker_time_s: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "pos_m", _frozen_array(self.pos_m, np.float64, (3,), "pos_m"))
        object.__setattr__(self, "quat", _frozen_array(self.quat, np.float64, (4,), "quat"))
        if not self.body:
            raise ValueError("body must be a non-empty name")


@dataclass(frozen=True, eq=False)
class MarkersSample:
    """Single (3-DOF) markers of one tracker frame, in the world frame.

    pos_m: (N, 3) world positions in metres. ids: (N,) the tracker's marker ids.
    quality: (N,) the tracker's per-marker quality (DTrack: 0..1). Other fields as PoseSample.
    """

    t_s: float
    pos_m: FloatArray
    ids: IntArray
    quality: FloatArray
    source: str
    tracker_time_s: float | None = None

    def __post_init__(self) -> None:
        pos = _frozen_array(self.pos_m, np.float64, (None, 3), "pos_m")
        n = pos.shape[0]
        object.__setattr__(self, "pos_m", pos)
        object.__setattr__(self, "ids", _frozen_array(self.ids, np.int64, (n,), "ids"))
        object.__setattr__(
            self, "quality", _frozen_array(self.quality, np.float64, (n,), "quality")
        )


@dataclass(frozen=True)
class OrderCommand:
    """An operator's strike order; order is one of ORDERS. source: edge and sender address."""

    order: str
    source: str

    def __post_init__(self) -> None:
        if self.order not in ORDERS:
            raise ValueError(f"unknown order {self.order!r}; expected one of {ORDERS}")


@dataclass(frozen=True)
class CharacterCommand:
    """An operator's request to switch the fighter's character to the one called name."""

    name: str
    source: str

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError("character name must not be empty")


Command = OrderCommand | CharacterCommand
