"""Issue 11's motion-quality targets on what `sparring strike` produces today.

Every character x every order x a grid of comfortable targets, for the built-in
library and databases built (once per session, with `sparring db build`) from
../shared/mocap/accad-male2 and ../shared/mocap/bandai-namco-1 (``--mirror``: Bandai's
only kick is a right one). Each strike is written as BVH text and measured from that
text alone (``sparring.server.quality``). A strike whose best clip misses a target is
played from the next (``adapt.fallback``) or refused with its reasons, as the issue
asks: the targets hold on every strike played, and the refusals are counted apart.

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
from sparring.server.adapt import fallback, offline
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
    """One strike and its figures (``adapt.commands.strike_quality``: from the BVH text
    alone; ``hit_m`` inf for an unreachable target), the clips the fallback passed over
    for it, or (``refused``) why no clip was played and no figures."""

    case: str
    clip: str
    values: dict[str, float]
    rejected: tuple[fallback.Rejected, ...] = ()
    refused: str = ""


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
    case = f"{ch.name} {order} {np.round(t, 2).tolist()}"
    try:
        made = adapt_commands.strike(db, order, t, ch, load)
    except fallback.RefusedError as refused:
        return Row(case, "", {}, refused.rejected, str(refused))
    return Row(case, made.search.clip, made.values, made.rejected)


_ROWS: dict[str, list[Row]] = {}


def every_row(name: str, databases: dict[str, Path]) -> list[Row]:
    """Every strike of the grid on database ``name``, refused or played (computed once
    per session)."""
    if name not in _ROWS:
        path = databases.get(name)
        db, load = adapt_commands.database(None if path is None else str(path), None)
        _ROWS[name] = [
            _row(db, load, ch, order, t)
            for ch, order in itertools.product(CHARS, ORDERS)
            for t in targets(order, ch.height_m)
        ]
    return _ROWS[name]


def rows(name: str, databases: dict[str, Path]) -> list[Row]:
    """The strikes of the grid on database ``name`` that are played."""
    return [r for r in every_row(name, databases) if not r.refused]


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

#: (database, target) pairs a played strike misses today (strict xfails: the worst figure
#: and where it comes from). None since the fallback (adapt.fallback): the search's first
#: choices still miss some (`make bench` counts them); those strikes are played from the
#: next clip or refused (``test_no_strike_of_the_grid_is_refused``).
FAILING: dict[tuple[str, str], str] = {}

#: Databases some strikes of the grid are refused on today, and why.
REFUSING: dict[str, str] = {
    "bandai": "6/72: the head-high kick-right on every character. Bandai's one right kick, "
    "kick_normal_001, is a roundhouse sweeping through on a straight leg: d(t) takes it out "
    "of reach, then folds the knee from straight to 120-145 degrees in 2-3 frames at "
    "contact, the kicking knee swinging round its leg line (1-2 flips); its mirror is a "
    "left kick",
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


@pytest.mark.parametrize(
    "db",
    [pytest.param(d, marks=[pytest.mark.xfail(strict=True, reason=REFUSING[d])] if d in REFUSING
                  else [], id=d) for d in ("library", "accad", "bandai")],
)  # fmt: skip
def test_no_strike_of_the_grid_is_refused(db: str, databases: dict[str, Path]) -> None:
    refused = [r for r in every_row(db, databases) if r.refused]
    assert not refused, f"{len(refused)} refused, e.g. {refused[0].case}: {refused[0].refused}"


@pytest.mark.parametrize("db", ["library", "accad", "bandai"])
def test_a_refusal_names_every_clip_tried_and_what_it_missed(
    db: str, databases: dict[str, Path]
) -> None:
    for r in every_row(db, databases):
        if r.refused:
            assert r.rejected and not r.clip
        for rej in r.rejected:
            assert rej.clip != r.clip and rej.misses
            assert all(m.split(" ")[0] in quality_targets.BOUNDS for m in rej.misses)
            if r.refused:
                assert rej.clip in r.refused and all(m in r.refused for m in rej.misses)


def test_the_fallback_plays_the_next_clip_where_the_first_misses(
    databases: dict[str, Path],
) -> None:
    """On ACCAD's capture the search's first choice misses a target for some strikes of
    the grid (a sidekick's knee, an uppercut's elbow): the next clip is played instead,
    and meets every target (``test_every_strike_meets_the_quality_target``)."""
    fell_back = [r for r in rows("accad", databases) if r.rejected]
    assert len(fell_back) >= 10
    assert {rej.clip for r in fell_back for rej in r.rejected} >= {"Male2_G1_SidekickLeadingLeft"}
