"""The second capture convention (Bandai Namco: 6 channels on every joint, bones along X)."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from sparring.server.adapt import body as bd
from sparring.server.adapt import capture, pipeline, solve
from sparring.server.adapt import decode as dc
from sparring.server.adapt import representation as rp
from sparring.server.adapt.offline import Clip, clip_of
from sparring.server.library import annotate
from sparring.server.motion import bvh, characters, joint_map
from tests.conftest import MOCAP

CHARS = list(characters.library().values())
BODIES = bd.stack([c.skeleton for c in CHARS])
TAKES = {
    "kick-right": "dataset-1_kick_normal_001",
    "punch-left": "dataset-1_punch_normal_001",
    "punch-right": "dataset-1_punch_normal_002",
}


@cache
def _source(order: str) -> tuple[rp.Rep, np.ndarray, int]:
    m = bvh.read(MOCAP / "bandai-namco-1" / f"{TAKES[order]}.bvh", scale=0.01)
    assert joint_map.detect(m.skeleton).convention == "bandai"
    ann = annotate.annotate(m)
    assert ann.type == order.split("-")[0] and ann.side == order.split("-")[1]
    contact = int(ann.contact_frames[0])  # the take's first strike
    c0 = clip_of(m)
    first = max(0, contact - 30)
    g, r = capture.to_root_frame(c0.gpos_m[first : contact + 30], c0.grot[first : contact + 30])
    clip = Clip(g, r, c0.body, c0.frame_time_s)
    return rp.encode(clip.gpos_m, clip.grot, clip.body), clip.planted(), contact - first


@pytest.mark.parametrize("order", sorted(TAKES))
def test_bandai_strikes_decode_onto_every_character(order: str) -> None:
    rep, _planted, _contact = _source(order)
    posed = dc.decode(rep, BODIES.per_character())
    assert np.all(np.isfinite(posed.gpos_m))
    lengths = np.linalg.norm(
        posed.gpos_m[..., 1:, :] - posed.gpos_m[..., bd.parents()[1:], :], axis=-1
    )
    expected = np.linalg.norm(np.stack([c.skeleton.offsets_m[1:] for c in CHARS]), axis=-1)
    np.testing.assert_allclose(
        lengths, np.broadcast_to(expected[:, None, :], lengths.shape), atol=1e-6
    )


@pytest.mark.parametrize("order", sorted(TAKES))
def test_bandai_strikes_hit_nearby_targets_within_a_centimetre(order: str) -> None:
    rep, planted, contact = _source(order)
    natural = dc.decode(rep.take(slice(contact, contact + 1)), BODIES.per_character()).gpos_m[
        :, 0, solve.chain(order).effector
    ]
    for offset in ([0.05, 0.0, 0.0], [0.0, -0.06, 0.0], [-0.04, 0.05, -0.05]):
        s = pipeline.adapt(rep, planted, BODIES, order, natural + np.array(offset), contact)
        assert np.all(s.residual_m < 0.01), (offset, s.residual_m)
        assert np.all(np.isfinite(s.gpos_m)) and s.gpos_m[..., 1].min() > -0.005
