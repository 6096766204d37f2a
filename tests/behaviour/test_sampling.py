from __future__ import annotations

import numpy as np
import pytest

from sparring.server.motion import quat, sampling
from sparring.server.motion.motion import Motion
from sparring.server.motion.skeleton import Skeleton


def two_frame_motion() -> Motion:
    skel = Skeleton(("root", "arm"), np.array([-1, 0]), np.array([[0, 1.0, 0], [0.5, 0, 0]]))
    lrot = quat.identity((3, 2))
    lrot[1:, 1] = quat.from_axis_angle(np.array([0.0, 0, 1]), np.pi / 2)
    root = np.array([[0.0, 1, 0], [1.0, 1, 0], [1.0, 1, 0]])
    return Motion.from_root(skel, root, lrot, 0.5)


def test_at_time_interpolates_between_frames() -> None:
    m = two_frame_motion()
    root, lrot = sampling.at_time(m, 0.25)
    np.testing.assert_allclose(root, [0.5, 1, 0])
    assert quat.angle(lrot[1]) == pytest.approx(np.pi / 4)
    root, _ = sampling.at_time(m, 10.0)  # clamped
    np.testing.assert_allclose(root, [1.0, 1, 0])


def test_loop_wraps_on_last_equals_first() -> None:
    m = two_frame_motion()
    a = sampling.at_time(m, 0.25, loop=True)
    b = sampling.at_time(m, 1.25, loop=True)  # one loop (2 intervals of 0.5 s) later
    np.testing.assert_allclose(a[0], b[0])


def test_blend_and_smoothstep() -> None:
    m = two_frame_motion()
    a, b = sampling.at_frame(m, 0), sampling.at_frame(m, 1)
    np.testing.assert_allclose(sampling.blend(a, b, 0.0)[0], a[0])
    np.testing.assert_allclose(sampling.blend(a, b, 1.0)[1], b[1], atol=1e-12)
    assert float(sampling.smoothstep(0.5)) == 0.5
    x = np.linspace(0, 1, 101)
    assert np.all(np.diff(sampling.smoothstep(x)) >= 0)
