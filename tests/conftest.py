"""Shared fixtures: where the team's shared real-world data lives."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
MOCAP = SHARED / "mocap"


@pytest.fixture(scope="session")
def mocap_dir() -> Path:
    # The suite runs against the real captures; their absence is a broken checkout, not a skip.
    assert MOCAP.is_dir(), f"the shared motion captures are missing: {MOCAP}"
    return MOCAP
