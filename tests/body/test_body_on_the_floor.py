"""The skinned body the viewer draws over what the live fighter played: no frame of a
session of guard, steps, turns and strikes on any character puts its surface under the
floor (the skeleton's joints staying above it is not enough: the soles lie below them)."""

from __future__ import annotations

import numpy as np
import pytest

from sparring.server.body import build, weights
from sparring.server.motion import characters, kinematics
from tests.behaviour.test_world_feet import NAMES, played

UNDER_M = 0.01  # issue 15: the mesh's lowest vertex at most 1 cm under the floor


def lowest_m(body: build.Body, grot: np.ndarray, gpos_m: np.ndarray, chunk: int = 16) -> np.ndarray:
    """``(F,)`` the skinned surface's lowest height per frame of ``(F, J, ...)`` poses."""
    out = []
    for at in range(0, len(grot), chunk):
        world = weights.world_matrices(grot[at : at + chunk], gpos_m[at : at + chunk])
        v = weights.skin(body.joints, body.weights, body.positions_m, body.inverse_bind, world)
        out.append(v[..., 1].min(axis=-1))
    return np.concatenate(out)


@pytest.mark.parametrize("lod", range(len(build.LOD_STEPS_M)))
@pytest.mark.parametrize("name", NAMES)
def test_the_skin_of_a_played_session_stays_on_the_floor(name: str, lod: int) -> None:
    motion = played(name)
    grot, gpos = kinematics.forward(motion.skeleton, motion.lrot, motion.lpos_m)
    low = lowest_m(build.build(characters.library()[name], lod=lod), grot, gpos)
    worst = int(np.argmin(low))
    assert low[worst] > -UNDER_M, f"{-low[worst] * 100:.1f} cm under the floor at frame {worst}"
    # and standing on it, not hovering: a sole touches the floor most of the session
    assert np.median(low) < 0.01
