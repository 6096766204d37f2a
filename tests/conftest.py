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


def pytest_configure(config: pytest.Config) -> None:
    """Compile the pose kernels once, before any worker starts: in a fresh checkout numba
    has no cache yet, and each worker and each server a test starts would compile them
    (about 9 s) at the same time, some inside a start-up a test is timing."""
    if hasattr(config, "workerinput"):  # a pytest-xdist worker: the controller did it
        return
    from sparring.server.motion import characters, pose_kernels

    pose_kernels.warm(next(iter(characters.library().values())).skeleton)
