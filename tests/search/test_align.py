"""Kovar's closed form against a numerical minimiser; eq. 1 scaling."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from sparring.server.search import align, bank, query


def _numerical(p: np.ndarray, p2: np.ndarray, w: np.ndarray) -> float:
    def cost(v: np.ndarray) -> float:
        return float(w @ np.sum((p - align.transform(p2, v[0], v[1], v[2])) ** 2, axis=1))

    starts = [[t, 0.0, 0.0] for t in np.linspace(-3.0, 3.0, 7)]
    opts = {"xatol": 1e-10, "fatol": 1e-12, "maxiter": 20000}
    return min(minimize(cost, s, method="Nelder-Mead", options=opts).fun for s in starts)


@pytest.mark.parametrize("seed", range(8))
def test_closed_form_matches_scipy_on_random_weighted_clouds(seed: int) -> None:
    rng = np.random.default_rng(seed)
    p, p2 = rng.normal(size=(13, 3)), rng.normal(size=(13, 3))
    w = rng.uniform(0.1, 2.0, 13)
    a = align.align(p, p2, w)
    assert a.cost == pytest.approx(_numerical(p, p2, w), rel=1e-7, abs=1e-9)
    moved = align.transform(p2, a.yaw_rad, a.x0, a.z0)
    assert float(w @ np.sum((p - moved) ** 2, axis=1)) == pytest.approx(float(a.cost), rel=1e-9)


def test_a_turned_and_shifted_copy_aligns_exactly() -> None:
    rng = np.random.default_rng(3)
    p2 = rng.normal(size=(10, 3))
    p = align.transform(p2, 2.5, 0.7, -1.2)
    a = align.align(p, p2)
    assert (float(a.yaw_rad), float(a.x0), float(a.z0)) == pytest.approx((2.5, 0.7, -1.2))
    assert float(a.cost) == pytest.approx(0.0, abs=1e-12)


def test_bank_agrees_with_the_closed_form() -> None:
    rng = np.random.default_rng(4)
    clouds, q, w = rng.normal(size=(50, 13, 3)), rng.normal(size=(13, 3)), rng.uniform(0.5, 2, 13)
    got = bank.prepare(clouds, w).align(q)
    ref = align.align(q[None], clouds, w)
    np.testing.assert_allclose(got.cost * w.sum(), ref.cost, rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(np.cos(got.yaw_rad - ref.yaw_rad), 1.0, atol=1e-5)


def test_eq1_scales_the_target_to_the_actor() -> None:
    c = np.array([0.2, 1.6, 0.8])
    np.testing.assert_allclose(query.scale_target(c, 1.75, 2.0), c * 1.75 / 2.0)
    np.testing.assert_allclose(query.scale_target(c, 1.75, 1.75), c)
    with pytest.raises(ValueError):
        query.scale_target(c, 1.75, 0.0)
