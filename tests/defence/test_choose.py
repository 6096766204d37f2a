"""Which defence meets a strike, by hand-checkable geometry (root frame, +Z facing)."""

from __future__ import annotations

import numpy as np
import pytest

from sparring.server.defence import choose, hits

HEAD = np.array([0.0, 1.6, 0.0])
TRUNK = np.array([0.0, 1.2, 0.0])
FIST = np.array([0.0, 1.6, 0.6])  # 0.6 m in front of the head, punching back along -Z


def _block(zone: str, forearm_m: tuple[float, float, float]) -> choose.Cover:
    return choose.Cover(f"block-{zone}", "block", zone, "LeftFist", np.array(forearm_m), HEAD,
                        0.1)  # fmt: skip


def test_the_meeting_point_is_the_nearest_on_the_path_but_short_of_the_target() -> None:
    way_in = choose.meeting_point(FIST, HEAD, np.array([0.1, 1.6, 0.3]), 0.16)
    np.testing.assert_allclose(way_in, [0.0, 1.6, 0.3])
    at_face = choose.meeting_point(FIST, HEAD, np.array([0.0, 1.6, 0.05]), 0.16)
    np.testing.assert_allclose(at_face, [0.0, 1.6, 0.16])  # not on the face
    behind = choose.meeting_point(FIST, HEAD, np.array([0.0, 1.6, 0.9]), 0.16)
    np.testing.assert_allclose(behind, FIST)  # not behind the fist


@pytest.mark.parametrize("height_m", [1.45, 1.75, 2.01])
def test_a_forearm_meets_a_trunk_punch_outside_the_trunk(height_m: float) -> None:
    """The trunk is wider than the head: its forearm must be out by the trunk's radius and
    its own, scaled with the character (0.16 m was inside a wide trunk's surface)."""
    s = height_m / hits.ACTOR_HEIGHT_M
    trunk = choose.intercept_m("trunk", height_m)
    assert trunk == pytest.approx((0.15 + 0.05) * s)
    assert choose.intercept_m("head", height_m) == pytest.approx(0.16 * s)
    assert trunk > choose.intercept_m("head", height_m)


def test_the_cheapest_block_of_the_zone_that_fits_wins() -> None:
    near, far = _block("head", (0.05, 1.6, 0.3)), _block("head", (0.25, 1.6, 0.3))
    low = _block("trunk", (0.0, 1.6, 0.3))  # on the path, but a trunk block
    fit = choose.choose([far, low, near], "head", FIST, HEAD - FIST, 0.16, HEAD)
    assert fit is not None and fit.cover is near
    np.testing.assert_allclose(fit.offset_m, [-0.05, 0.0, 0.0], atol=1e-12)
    too_far = _block("head", (0.5, 1.6, 0.3))  # 0.5 m off the path: more than MAX_FIT_M
    assert choose.choose([too_far], "head", FIST, HEAD - FIST, 0.16, HEAD) is None
