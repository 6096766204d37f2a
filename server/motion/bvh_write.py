"""BVH writing: the inverse of ``sparring.server.motion.bvh.parse``.

The file keeps each joint's channels as the skeleton lists them (so a file read and
written again has the same layout); lengths are written in metres unless ``scale``
says otherwise (file units = metres / scale). Angles are written with 10
significant digits, enough for joint positions to survive a round trip to 1e-6.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import quat
from sparring.server.motion.motion import Motion
from sparring.server.motion.skeleton import POSITION_CHANNELS, Skeleton

_FMT = "%.10g"


def _hierarchy_lines(skel: Skeleton, scale: float) -> list[str]:
    out: list[str] = ["HIERARCHY"]
    ends: dict[int, list[NDArray[np.float64]]] = {}
    for parent, off in zip(skel.end_parents, skel.end_offsets_m, strict=True):
        ends.setdefault(int(parent), []).append(off)

    def emit(j: int, indent: str) -> None:
        keyword = "ROOT" if j == 0 else "JOINT"
        out.append(f"{indent}{keyword} {skel.names[j]}")
        out.append(f"{indent}{{")
        inner = indent + "\t"
        out.append(f"{inner}OFFSET " + " ".join(_FMT % v for v in skel.offsets_m[j] / scale))
        chans = skel.channels[j]
        out.append(f"{inner}CHANNELS {len(chans)}" + "".join(f" {c}" for c in chans))
        for child in skel.children(j):
            emit(int(child), inner)
        for off in ends.get(j, []):
            out.append(f"{inner}End Site")
            out.append(f"{inner}{{")
            out.append(f"{inner}\tOFFSET " + " ".join(_FMT % v for v in off / scale))
            out.append(f"{inner}}}")
        out.append(f"{indent}}}")

    emit(0, "")
    return out


def _channel_values(motion: Motion, scale: float) -> NDArray[np.float64]:
    skel = motion.skeleton
    columns: list[NDArray[np.float64]] = []
    for j, chans in enumerate(skel.channels):
        order = skel.rotation_order(j)
        if not skel.has_position(j) and not np.allclose(
            motion.lpos_m[:, j], skel.offsets_m[j], atol=1e-9
        ):
            raise ValueError(
                f"joint {skel.names[j]!r} is translated but has no position channels to store it"
            )
        angles = np.rad2deg(quat.to_euler(order, motion.lrot[:, j])) if len(order) == 3 else None
        if order and angles is None:
            raise ValueError(
                f"joint {skel.names[j]!r}: writing {len(order)} rotation channels is unsupported"
            )
        rot_i = 0
        for c in chans:
            if c in POSITION_CHANNELS:
                columns.append(motion.lpos_m[:, j, POSITION_CHANNELS.index(c)] / scale)
            else:
                assert angles is not None
                columns.append(angles[:, rot_i])
                rot_i += 1
    return np.stack(columns, axis=1) if columns else np.zeros((motion.n_frames, 0))


def dumps(motion: Motion, *, scale: float = 1.0) -> str:
    """BVH text for ``motion``; file lengths are metres / ``scale``."""
    lines = _hierarchy_lines(motion.skeleton, scale)
    lines += ["MOTION", f"Frames: {motion.n_frames}", f"Frame Time: {motion.frame_time_s:.10g}"]
    buf = io.StringIO()
    np.savetxt(buf, _channel_values(motion, scale), fmt=_FMT, delimiter=" ")
    return "\n".join(lines) + "\n" + buf.getvalue()


def write(path: str | Path, motion: Motion, *, scale: float = 1.0) -> None:
    """Write ``motion`` to ``path`` as BVH (metres unless ``scale`` says otherwise)."""
    Path(path).write_text(dumps(motion, scale=scale), encoding="utf-8")
