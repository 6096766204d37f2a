"""Issue 11's motion-quality targets on what `sparring strike` produces today.

Every character x every order x a grid of comfortable targets, for the built-in
library and databases built (once per session, with `sparring db build`) from
../shared/mocap/accad-male2 and ../shared/mocap/bandai-namco-1 (``--mirror``: Bandai's
only kick is a right one). Each strike is written as BVH text and measured from that
text alone (``sparring.server.quality``).

A target a database misses today is a strict xfail naming the measured figure, so it
turns into a failing "XPASS" (and must become a plain test) the day a fix meets it.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from sparring.bench.quality import targets
from sparring.server import cli
from sparring.server.adapt import commands as adapt_commands
from sparring.server.adapt import offline
from sparring.server.motion import characters
from sparring.server.quality import targets as quality_targets
from sparring.server.search.database import Database
from tests.conftest import MOCAP

CHARS = list(characters.library().values())
Loader = Callable[[str], offline.Clip]
ORDERS = ("kick-left", "kick-right", "punch-left", "punch-right")
#: Capture folders and their extra `db build` flags.
SOURCES = {"accad": (MOCAP / "accad-male2", []), "bandai": (MOCAP / "bandai-namco-1", ["--mirror"])}

#: Issue 11's targets.
PELVIS_RATIO_MIN = 0.70
LOWEST_JOINT_MIN_M = -0.01
SUPPORT_SKATING_MAX_M = 0.01
CONTACT_SKATING_MAX_M = 0.02
JOINT_SPEED_MAX_M_S = 15.0
ROOT_SPEED_MAX_M_S = 4.0
BONE_CHANGE_MAX_M = 1e-6  # "exact", at the BVH text's precision
HIT_MAX_M = 0.01


@dataclass(frozen=True)
class Row:
    """One produced strike and its figures (``adapt.commands.strike_quality``: from the
    BVH text alone; ``hit_m`` inf for an unreachable target)."""

    case: str
    clip: str
    values: dict[str, float]


@pytest.fixture(scope="session")
def databases(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A self-contained database file per capture, built once with `sparring db build`."""
    out = tmp_path_factory.mktemp("quality-db")
    built = {}
    for name, (folder, flags) in SOURCES.items():
        path = out / f"{name}.npz"
        assert cli.main(["db", "build", str(folder), *flags, "--out", str(path)]) == 0
        built[name] = path
    return built


def _row(db: Database, load: Loader, ch: characters.Character, order: str, t: np.ndarray) -> Row:
    res, out, _ = adapt_commands.strike(db, order, t, ch, load)
    values, _ = adapt_commands.strike_quality(out, order, t, ch)
    return Row(f"{ch.name} {order} {np.round(t, 2).tolist()}", res.clip, values)


_ROWS: dict[str, list[Row]] = {}


def rows(name: str, databases: dict[str, Path]) -> list[Row]:
    """Every strike of the grid on database ``name`` (computed once per session)."""
    if name not in _ROWS:
        path = databases.get(name)
        db, load = adapt_commands.database(None if path is None else str(path), None)
        _ROWS[name] = [
            _row(db, load, ch, order, t)
            for ch, order in itertools.product(CHARS, ORDERS)
            for t in targets(order, ch.height_m)
        ]
    return _ROWS[name]


@dataclass(frozen=True)
class Target:
    """One of issue 11's targets: a figure of each row, and the bound it must keep."""

    figure: str
    bound: float
    at_least: bool  # True: figure >= bound; False: figure <= bound

    def value(self, row: Row) -> float:
        return row.values[self.figure]  # an unreachable comfortable target: hit_m inf

    def worst(self, table: list[Row]) -> tuple[float, Row]:
        pick = min if self.at_least else max
        row = pick(table, key=self.value)
        return self.value(row), row

    def met(self, value: float) -> bool:
        return value >= self.bound if self.at_least else value <= self.bound


TARGETS = {
    "pelvis": Target("pelvis_ratio", PELVIS_RATIO_MIN, True),
    "floor": Target("lowest_joint_m", LOWEST_JOINT_MIN_M, True),
    # No sole under the floor either: a heel below a flat foot's (``lowest_heel_m``).
    "heel": Target("lowest_heel_m", LOWEST_JOINT_MIN_M, True),
    "support_skating": Target("support_skating_m", SUPPORT_SKATING_MAX_M, False),
    "contact_skating": Target("worst_skating_m", CONTACT_SKATING_MAX_M, False),
    "joint_speed": Target("peak_joint_speed_m_s", JOINT_SPEED_MAX_M_S, False),
    "root_speed": Target("root_speed_m_s", ROOT_SPEED_MAX_M_S, False),
    "bones": Target("bone_change_m", BONE_CHANGE_MAX_M, False),
    "flips": Target("flips", 0.0, False),
    "hit": Target("hit_m", HIT_MAX_M, False),
}

#: (database, target) pairs missed today: the worst figure measured (at the commit that
#: wrote them; strikes missing / strikes in the grid) and where it comes from. The library
#: meets every target since the blends hold the planted feet (adapt.footing); the root
#: speed is met everywhere since the solver paces the trunk and pelvis turn over the strike.
FAILING: dict[tuple[str, str], str] = {
    ("accad", "contact_skating"): "2.3 cm, giant kick-left Male2_G1_SidekickLeadingLeft, 7/72: "
    "the slow end of the capture's skip on the support foot, before the plant",
    ("accad", "flips"): "5 elbow flips, giant punch-left Male2_E7_UppercutLeft, 21/72",
    ("bandai", "support_skating"): "1.8 cm, lanky punch-left punch_normal_001, 3/72: the "
    "support foot shuffles under the pinned plant during the punch",
    ("bandai", "flips"): "4 elbow flips, kid punch-right punch_normal_002, 26/72: the "
    "capture's arm turns its elbow over as it straightens (a corkscrew punch), which a "
    "character whose arm stays bent shows as an elbow turning round",
}


def _cases() -> list[object]:
    out = []
    for db, name in itertools.product(("library", "accad", "bandai"), TARGETS):
        why = FAILING.get((db, name))
        marks = [pytest.mark.xfail(strict=True, reason=why)] if why else []
        out.append(pytest.param(db, name, marks=marks, id=f"{db}-{name}"))
    return out


@pytest.mark.parametrize(("db", "target"), _cases())
def test_every_strike_meets_the_quality_target(
    db: str, target: str, databases: dict[str, Path]
) -> None:
    t = TARGETS[target]
    value, row = t.worst(rows(db, databases))
    assert t.met(value), f"{target}: {value:.4g} (bound {t.bound}) on {row.case} ({row.clip})"


def test_the_products_bounds_are_the_issues() -> None:
    """``sparring strike`` and ``make bench`` judge by ``quality.targets.BOUNDS``: the same
    figures and bounds as asserted here, so neither can drift from issue 11's numbers."""
    assert {t.figure: (t.bound, t.at_least) for t in TARGETS.values()} == quality_targets.BOUNDS
