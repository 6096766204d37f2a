"""Tracker -> world calibration: an axis permutation/sign matrix, a scale and an offset.

A point p measured in a tracker's frame maps to the world frame (right-handed, metres, Y up)
as

    p_world = scale * (C @ p_tracker) + offset_m

with C (3, 3) orthonormal (a permutation with signs, or any rotation). An orientation R
measured in the tracker frame (body -> tracker) maps to

    R_world = C @ R_tracker @ C.T

which is a proper rotation even if C is a mirror (det -1), because C appears twice. The
quaternion form needs no matrix round trip: conjugating by C rotates the quaternion's vector
part by det(C) * C and keeps w.

Presets:
- "identity": the tracker already reports world metres (e.g. an OSC bridge set up for us).
- "dtrack-room": ART DTrack rooms are right-handed with Z up and report millimetres. We keep
  tracker X as world X, send tracker Z (up) to world Y, and tracker Y to world -Z:
  (x, y, z) -> (x, z, -y). That is the rotation of -90 degrees about X (det +1), so handedness
  is kept; the other obvious choice, (x, z, y), is a mirror and would flip every rotation's
  sense. Scale 0.001 (mm -> m), offset 0. Which way the room's Y points relative to where the
  fighter stands is site-specific: set `offset_m` or a different `axes` in the config.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

_ORTHO_TOL = 1e-9


def _readonly(value: npt.ArrayLike, shape: tuple[int, ...], name: str) -> FloatArray:
    array = np.array(value, dtype=np.float64)
    if array.shape != shape or not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be a finite array of shape {shape}, got {array.shape}")
    array.flags.writeable = False
    return array


@dataclass(frozen=True, eq=False)
class Calibration:
    """axes: (3, 3) orthonormal C; scale: tracker units -> metres (> 0); offset_m: (3,) world m."""

    axes: FloatArray = field(default_factory=lambda: np.eye(3))
    scale: float = 1.0
    offset_m: FloatArray = field(default_factory=lambda: np.zeros(3))
    _quat_axes: FloatArray = field(init=False, repr=False)
    is_identity: bool = field(init=False, repr=False)

    def __post_init__(self) -> None:
        axes = _readonly(self.axes, (3, 3), "axes")
        if not np.allclose(axes @ axes.T, np.eye(3), atol=_ORTHO_TOL, rtol=0):
            raise ValueError("axes must be orthonormal (a permutation with signs, or a rotation)")
        if not (np.isfinite(self.scale) and self.scale > 0):
            raise ValueError(f"scale must be positive and finite, got {self.scale}")
        object.__setattr__(self, "axes", axes)
        object.__setattr__(self, "scale", float(self.scale))
        object.__setattr__(self, "offset_m", _readonly(self.offset_m, (3,), "offset_m"))
        object.__setattr__(self, "_quat_axes", np.linalg.det(axes) * axes)
        identity = bool(np.array_equal(axes, np.eye(3)) and self.scale == 1.0)
        object.__setattr__(self, "is_identity", identity and not np.any(self.offset_m))

    def positions(self, p_tracker: npt.ArrayLike) -> FloatArray:
        """(..., 3) tracker-frame points in tracker units -> (..., 3) world metres."""
        p = np.asarray(p_tracker, dtype=np.float64)
        if self.is_identity:
            return p.copy()
        return self.scale * (p @ self.axes.T) + self.offset_m

    def rotations(self, r_tracker: npt.ArrayLike) -> FloatArray:
        """(..., 3, 3) body -> tracker rotations -> (..., 3, 3) body -> world rotations."""
        r = np.asarray(r_tracker, dtype=np.float64)
        return self.axes @ r @ self.axes.T

    def quaternions(self, q_tracker: npt.ArrayLike) -> FloatArray:
        """(..., 4) x, y, z, w tracker-frame quaternions -> (..., 4) world-frame quaternions."""
        q = np.asarray(q_tracker, dtype=np.float64)
        if self.is_identity:
            return q.copy()
        vector = q[..., :3] @ self._quat_axes.T
        return np.concatenate([vector, q[..., 3:4]], axis=-1)


IDENTITY = Calibration()
DTRACK_ROOM = Calibration(
    axes=np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]),
    scale=0.001,
)
PRESETS: dict[str, Calibration] = {"identity": IDENTITY, "dtrack-room": DTRACK_ROOM}


def preset(name: str) -> Calibration:
    """The named preset ("identity" or "dtrack-room"); ValueError for any other name."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown calibration preset {name!r}; have {sorted(PRESETS)}") from None


def from_config(config: Mapping[str, object]) -> Calibration:
    """A calibration from a config mapping: optional "preset", then "axes", "scale", "offset_m"
    override the preset's values. ValueError on anything invalid."""
    unknown = set(config) - {"preset", "axes", "scale", "offset_m"}
    if unknown:
        raise ValueError(f"unknown calibration keys {sorted(unknown)}")
    base = preset(str(config.get("preset", "identity")))
    scale = config.get("scale", base.scale)
    if not isinstance(scale, int | float) or isinstance(scale, bool):
        raise ValueError(f"scale must be a number, got {scale!r}")
    return Calibration(
        axes=np.asarray(config.get("axes", base.axes), dtype=np.float64),
        scale=float(scale),
        offset_m=np.asarray(config.get("offset_m", base.offset_m), dtype=np.float64),
    )
