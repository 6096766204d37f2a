"""Accuracy over a grid of targets x every character x every order (library and ACCAD)."""

from __future__ import annotations

import itertools
from functools import cache

import numpy as np
import pytest

from sparring.server.adapt import body as bd
from sparring.server.adapt import capture, feet, pipeline, solve
from sparring.server.adapt import decode as dc
from sparring.server.adapt import representation as rp
from sparring.server.adapt.offline import Clip, clip_of
from sparring.server.library import annotate, catalog
from sparring.server.motion import bvh, characters
from tests.conftest import MOCAP

CHARS = list(characters.library().values())
BODIES = bd.stack([c.skeleton for c in CHARS])
LIBRARY = {"punch-left": "punch-middle-left", "punch-right": "punch-middle-right",
           "kick-left": "kick-middle-left", "kick-right": "kick-middle-right"}
ACCAD = {"punch-left": "Male2_E1_JabLeft", "punch-right": "Male2_E4_CrossRight",
         "kick-left": "Male2_G8_RoundhouseLeft", "kick-right": "Male2_G2_FrontKick"}
#: Offsets from the character's own contact point, metres: near enough for every body.
GRID = [np.array(v) for v in itertools.product((-0.06, 0.06), (-0.08, 0.0, 0.08), (-0.08, 0.0))]
#: Further out (the captured jab and cross are already near full extension there).
FURTHER = [np.array(v) for v in itertools.product((-0.06, 0.06), (-0.08, 0.0, 0.08), (0.04,))]


@cache
def _source(db: str, order: str) -> tuple[rp.Rep, np.ndarray, int]:
    if db == "library":
        name = LIBRARY[order]
        clip = clip_of(catalog.load_motion(name))
        contact = int(catalog.clip_info(name).contact_frame or 0)
    else:
        m = bvh.read(MOCAP / "accad-male2" / f"{ACCAD[order]}.bvh", scale=0.01)
        c0 = clip_of(m)
        g, r = capture.to_root_frame(c0.gpos_m, c0.grot)
        clip = Clip(g, r, c0.body, c0.frame_time_s)
        contact = int(annotate.annotate(m).contact_frame or 0)
    rep = rp.encode(clip.gpos_m, clip.grot, clip.body)
    return rep, clip.planted(), contact


def _natural(rep: rp.Rep, order: str, contact: int) -> np.ndarray:
    posed = dc.decode(rep.take(slice(contact, contact + 1)), BODIES.per_character())
    return posed.gpos_m[:, 0, solve.chain(order).effector]


def _check_body(s: pipeline.Strike, order: str, planted: np.ndarray) -> None:
    g = s.gpos_m
    assert np.all(np.isfinite(g))
    a, b = BODIES.limb_m()
    span = np.linalg.norm(g[..., bd.LIMB_END, :] - g[..., bd.LIMB_ROOT, :], axis=-1)
    assert np.all(span <= (a + b)[:, None, :] * (1.0 + 1e-9)), "hyperextended limb"
    assert g[..., bd.FEET[0]:, 1].min() > -0.005 and g[..., bd.TOE_TIPS, 1].min() > -0.005
    first, last = s.window
    sup = pipeline.support_side(order, planted, first, last)
    # Still while the capture has it planted (turning on its ball or, toes up, on its heel:
    # each frame's step is its stiller point's); where the performer steps on it, it steps.
    held = planted[first : last + 1, sup]
    foot = g[:, first : last + 1][:, :, [bd.FEET[sup], bd.TOE_BASES[sup]]][..., [0, 2]]
    step = np.linalg.norm(np.diff(foot, axis=1), axis=-1).min(axis=-1)  # (C, F - 1)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], held.astype(np.int8), [0]))))
    assert edges.size, "the support foot is never planted in the window"
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        drift = step[:, a : b - 1].sum(axis=1)
        assert drift.max() < 0.01, f"support foot drifted {drift.max():.4f} m in frames {a}-{b}"


@pytest.mark.parametrize("db", ["library", "accad"])
@pytest.mark.parametrize("order", solve.ORDERS)
def test_reachable_targets_are_hit_within_a_centimetre(db: str, order: str) -> None:
    rep, planted, contact = _source(db, order)
    natural = _natural(rep, order, contact)
    for offset in GRID:
        s = pipeline.adapt(rep, planted, BODIES, order, natural + offset, contact)
        assert np.all(s.residual_m < 0.01), (offset, s.residual_m)
        assert np.all(s.reachable)
        _check_body(s, order, planted)


@pytest.mark.parametrize("db", ["library", "accad"])
@pytest.mark.parametrize("order", solve.ORDERS)
def test_further_targets_are_hit_or_reported_with_their_residual(db: str, order: str) -> None:
    rep, planted, contact = _source(db, order)
    natural = _natural(rep, order, contact)
    for offset in FURTHER:
        s = pipeline.adapt(rep, planted, BODIES, order, natural + offset, contact)
        assert np.array_equal(s.reachable, s.residual_m < 0.01)
        assert np.all(s.residual_m < 0.03), (offset, s.residual_m)
        _check_body(s, order, planted)


@pytest.mark.parametrize("db", ["library", "accad"])
@pytest.mark.parametrize("order", solve.ORDERS)
def test_out_of_reach_targets_get_the_closest_pose_and_a_residual(db: str, order: str) -> None:
    rep, planted, contact = _source(db, order)
    far = _natural(rep, order, contact) + np.array([0.0, 0.8, 2.0])
    s = pipeline.adapt(rep, planted, BODIES, order, far, contact)
    assert not np.any(s.reachable)
    assert np.all(np.isfinite(s.residual_m)) and np.all(s.residual_m > 0.5)
    closer = np.linalg.norm(s.gpos_m[:, contact, s.effector] - far, axis=-1)
    natural = np.linalg.norm(_natural(rep, order, contact) - far, axis=-1)
    assert np.all(closer < natural)
    _check_body(s, order, planted)


def test_planted_feet_do_not_slide_on_any_character() -> None:
    rep, planted, _ = _source("library", "punch-left")
    ft = pipeline.plan_feet(rep, BODIES.per_character(), planted)
    posed = dc.decode(rep, BODIES.per_character(), ft)
    tb = feet.toe_bases(posed.gpos_m)
    for side in (0, 1):
        run = planted[:, side]
        moved = np.linalg.norm(np.diff(tb[:, run, side][..., [0, 2]], axis=1), axis=-1)
        assert moved.max(initial=0.0) < 1e-9
