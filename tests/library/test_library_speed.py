"""The built-in strikes move as fast as people do: each strike point's peak speed lies within
the range the shared captures (../shared/mocap/accad-male2) measure for the same kind of strike.

Speed is the strike joint's travel between consecutive frames over the frame time (30 Hz in
both the captures and the library), with no filtering; the captures' strike joints and kinds
come from the automatic annotation, so nothing here names a capture file.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from sparring.server.library import annotate, catalog
from sparring.server.motion import bvh, kinematics, units
from sparring.server.motion.motion import Motion
from tests.conftest import MOCAP

STRIKES = [c for c in catalog.load_catalog() if c.type in ("kick", "punch")]


def peak_speed_m_s(motion: Motion, joint: str) -> float:
    p = kinematics.positions(motion)[:, motion.skeleton.index(joint)]
    return float(np.linalg.norm(np.diff(p, axis=0), axis=-1).max() / motion.frame_time_s)


@cache
def captured_peaks_m_s() -> dict[str, tuple[float, ...]]:
    peaks: dict[str, list[float]] = {"kick": [], "punch": []}
    for path in sorted((MOCAP / "accad-male2").glob("*.bvh")):
        m = bvh.read(path, scale=units.guess_scale_file(path))
        a = annotate.annotate(m)
        if a.type in peaks and a.strike_joint is not None:
            peaks[a.type].append(peak_speed_m_s(m, a.strike_joint))
    return {k: tuple(v) for k, v in peaks.items()}


def test_the_captures_give_a_range_for_each_kind() -> None:
    peaks = captured_peaks_m_s()
    assert len(peaks["punch"]) >= 8 and len(peaks["kick"]) >= 8
    # A person's fist at its fastest is several metres a second, a kick's foot faster still.
    assert min(peaks["punch"]) > 4.0 and max(peaks["kick"]) > max(peaks["punch"])


@pytest.mark.parametrize("info", STRIKES, ids=lambda c: c.name)
def test_a_builtin_strike_peaks_within_the_captured_range(info: catalog.ClipInfo) -> None:
    peaks = captured_peaks_m_s()[info.type]
    assert info.strike_joint is not None
    speed = peak_speed_m_s(catalog.load_motion(info.name), info.strike_joint)
    assert min(peaks) <= speed <= max(peaks), (speed, min(peaks), max(peaks))
