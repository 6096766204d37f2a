"""Issue 11's motion-quality targets, and which of them a produced strike misses.

The bounds every strike must keep, on every character and database (``BOUNDS``: figure ->
bound, and whether the figure must be at least or at most it). ``misses`` names the
figures that break theirs, with the value and the bound, so a strike that is played
anyway says why it should not have been (``sparring strike``'s report, ``make bench``).
"""

from __future__ import annotations

from collections.abc import Mapping

from sparring.server.quality.figures import Quality

#: figure -> (bound, at least). Metres, m/s; flips counted; hit_m inf when unreachable.
BOUNDS: dict[str, tuple[float, bool]] = {
    "pelvis_ratio": (0.70, True),
    "lowest_joint_m": (-0.01, True),
    "lowest_heel_m": (-0.01, True),
    "support_skating_m": (0.01, False),
    "worst_skating_m": (0.02, False),
    "peak_joint_speed_m_s": (15.0, False),
    "root_speed_m_s": (4.0, False),
    "bone_change_m": (1e-6, False),
    "flips": (0.0, False),
    "hit_m": (0.01, False),
}


#: The figures of ``BOUNDS`` (and the skating p99) a ``Quality`` itself holds.
_OF_QUALITY = ("pelvis_ratio", "lowest_joint_m", "lowest_heel_m", "worst_skating_m",
               "skating_p99_m", "peak_joint_speed_m_s", "root_speed_m_s", "bone_change_m")


def values_of(q: Quality) -> dict[str, float]:
    """The figures of one motion under the names of ``BOUNDS`` (flips counted), all but
    the two a motion alone cannot give: the support foot's held skating and the hit."""
    return {k: float(getattr(q, k)) for k in _OF_QUALITY} | {"flips": float(q.n_flips)}


def met(figure: str, value: float) -> bool:
    """Whether ``value`` keeps ``figure``'s bound."""
    bound, at_least = BOUNDS[figure]
    return value >= bound if at_least else value <= bound


def misses(values: Mapping[str, float]) -> list[str]:
    """``"figure value (bound)"`` for each figure of ``values`` that breaks its bound, in
    ``BOUNDS`` order (figures ``values`` lacks are not judged)."""
    out = []
    for figure, (bound, at_least) in BOUNDS.items():
        if figure in values and not met(figure, float(values[figure])):
            sign = ">=" if at_least else "<="
            out.append(f"{figure} {float(values[figure]):.4g} ({sign} {bound:g})")
    return out
