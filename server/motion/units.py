"""Length units of unknown BVH files, and the floor under a clip.

BVH has no unit field: ACCAD and Bandai write centimetres, CMU's 3dsMax-friendly
conversions keep the ASF length unit (x0.056444 to metres), some tools write metres or
inches. ``guess_scale`` tells them apart by how long a human leg would be in each unit,
so the database builder can be pointed at a folder of unknown files. The candidate
units are at least a factor 2.2 apart, and adult legs (hip to ankle) vary within
0.65-1.05 m, so the nearest candidate is the right one for any adult-sized actor.

Skeletons given to ``guess_scale`` must hold file units (``bvh.read(path)``, scale 1);
the result is the ``scale`` to read them with.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import bvh, joint_map
from sparring.server.motion.joint_map import JointMap
from sparring.server.motion.skeleton import Skeleton

#: Unit name -> metres per unit.
UNITS: dict[str, float] = {
    "m": 1.0,
    "cmu": 0.056444,
    "inch": 0.0254,
    "cm": 0.01,
    "mm": 0.001,
}

#: Typical adult hip-to-ankle length, metres (0.49 x 1.7 m).
LEG_TYPICAL_M = 0.83
#: Typical length of the four longest bones (thighs and shins), metres, for unknown rigs.
LONG_BONE_TYPICAL_M = 0.42
#: A guess further than this factor from the typical size is refused.
MAX_RATIO = 1.8

_FOOT_ROLES = ("ankle", "toe", "toe_tip")


class UnitsError(ValueError):
    """No unit makes this skeleton human-sized."""


def _skeleton_of(source: Skeleton | str) -> Skeleton:
    if isinstance(source, Skeleton):
        return source
    return header_skeleton(source)


def header_skeleton(text: str, source: str = "<string>") -> Skeleton:
    """The skeleton of BVH ``text`` in file units, parsing the HIERARCHY only.

    The MOTION block is replaced by a single zero frame, so a long take costs nothing.
    """
    head = re.split(r"^\s*MOTION\s*$", text, maxsplit=1, flags=re.MULTILINE)[0]
    n_channels = sum(int(n) for n in re.findall(r"CHANNELS\s+(\d+)", head))
    stub = f"{head.rstrip()}\nMOTION\nFrames: 1\nFrame Time: 1\n{' '.join(['0'] * n_channels)}\n"
    return bvh.parse(stub, source=source).skeleton


def size_in_file_units(skeleton: Skeleton) -> tuple[float, float]:
    """``(size, typical_m)``: a body length in file units and its typical value in metres.

    The leg (hip -> knee -> ankle) when a joint map fits, else the mean of the four
    longest bones (thighs and shins in every rig seen so far).
    """
    try:
        jm = joint_map.detect(skeleton)
    except joint_map.JointMapError:
        lengths = np.sort(np.linalg.norm(skeleton.offsets_m[1:], axis=1))[::-1]
        return float(lengths[:4].mean()), LONG_BONE_TYPICAL_M
    return joint_map.leg_length_m(skeleton, jm), LEG_TYPICAL_M


def guess_scale(source: Skeleton | str) -> float:
    """Metres per file unit for a skeleton in file units, or for BVH text.

    Returns one of ``UNITS``' values; raises UnitsError if none gives a human size.
    """
    size, typical_m = size_in_file_units(_skeleton_of(source))
    if not size > 0.0:
        raise UnitsError("the skeleton has no length (all offsets are zero)")
    best = min(UNITS.values(), key=lambda s: abs(math.log(size * s / typical_m)))
    if abs(math.log(size * best / typical_m)) > math.log(MAX_RATIO):
        raise UnitsError(
            f"no unit makes this skeleton human-sized: size {size:g} file units, "
            f"closest {size * best:.3f} m with {unit_name(best)} (typical {typical_m} m)"
        )
    return best


def guess_scale_file(path: str | Path) -> float:
    """``guess_scale`` of a BVH file, reading only its header."""
    path = Path(path)
    return guess_scale(header_skeleton(path.read_text(encoding="utf-8"), str(path)))


def unit_name(scale: float) -> str:
    """The ``UNITS`` name of a scale (``"cm"`` for 0.01), or the number as text."""
    return next((n for n, s in UNITS.items() if math.isclose(s, scale)), f"{scale:g} m")


def foot_indices(jm: JointMap) -> NDArray[np.int64]:
    """``(6,)`` joint indices of both ankles, toe bases and toe tips."""
    return np.concatenate([jm.sided(r) for r in _FOOT_ROLES])


def floor_m(positions: NDArray[np.float64], jm: JointMap) -> float:
    """Floor height: the lowest foot joint (ankle, toe, toe tip) over the clip, metres.

    ``positions``: ``(..., J, 3)``, Y up. The joint, not the sole: toe joints sit 2-5 cm
    above the real floor, which the height estimates allow for.
    """
    return float(np.asarray(positions)[..., foot_indices(jm), 1].min())


def grounded(positions: NDArray[np.float64], jm: JointMap) -> NDArray[np.float64]:
    """``positions`` shifted in Y so that the floor is at 0 (a new array)."""
    p = np.array(positions, dtype=np.float64)
    p[..., 1] -= floor_m(p, jm)
    return p
