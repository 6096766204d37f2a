import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from sparring.server.motion import quat

finite = st.floats(-10, 10, allow_nan=False, width=64)


def unit_quats(n: int) -> st.SearchStrategy[np.ndarray]:
    return (
        arrays(np.float64, (n, 4), elements=finite)
        .filter(lambda a: bool(np.all(np.linalg.norm(a, axis=1) > 1e-3)))
        .map(quat.normalize)
    )


@settings(max_examples=50)
@given(unit_quats(5), unit_quats(5))
def test_mul_matches_scipy(a: np.ndarray, b: np.ndarray) -> None:
    expected = (Rotation.from_quat(a) * Rotation.from_quat(b)).as_matrix()
    got = Rotation.from_quat(quat.mul(a, b)).as_matrix()
    np.testing.assert_allclose(got, expected, atol=1e-9)


@settings(max_examples=50)
@given(unit_quats(5), arrays(np.float64, (5, 3), elements=finite))
def test_apply_matches_scipy_and_inverse_undoes(q: np.ndarray, v: np.ndarray) -> None:
    np.testing.assert_allclose(quat.apply(q, v), Rotation.from_quat(q).apply(v), atol=1e-9)
    np.testing.assert_allclose(quat.apply(quat.inv(q), quat.apply(q, v)), v, atol=1e-9)


@settings(max_examples=50)
@given(unit_quats(4), unit_quats(4))
def test_products_stay_unit(a: np.ndarray, b: np.ndarray) -> None:
    np.testing.assert_allclose(np.linalg.norm(quat.mul(a, b), axis=-1), 1.0, atol=1e-12)


@settings(max_examples=50)
@given(arrays(np.float64, (4, 3), elements=finite), arrays(np.float64, (3,), elements=finite))
def test_cross_equals_numpys_and_broadcasts(a: np.ndarray, b: np.ndarray) -> None:
    np.testing.assert_array_equal(quat.cross(a, b), np.cross(a, b))
    np.testing.assert_array_equal(quat.cross(b, a[1]), np.cross(b, a[1]))
    np.testing.assert_array_equal(quat.cross(list(b), [0.0, 1.0, 0.0]), np.cross(b, [0, 1, 0]))


def test_mul_batched_equals_single() -> None:
    rng = np.random.default_rng(1)
    a = quat.normalize(rng.standard_normal((3, 7, 4)))
    b = quat.normalize(rng.standard_normal((3, 7, 4)))
    batched = quat.mul(a, b)
    for i in range(3):
        for j in range(7):
            np.testing.assert_allclose(batched[i, j], quat.mul(a[i, j], b[i, j]), atol=1e-15)


def test_between_maps_u_onto_v_including_opposites() -> None:
    u = np.array([[1.0, 0, 0], [0, 1, 0], [0, 0, 2], [1, 1, 0]])
    v = np.array([[0.0, 1, 0], [0, -3, 0], [0, 0, 5], [-1, -1, 0]])
    q = quat.between(u, v)
    mapped = quat.apply(q, u / np.linalg.norm(u, axis=1, keepdims=True))
    np.testing.assert_allclose(mapped, v / np.linalg.norm(v, axis=1, keepdims=True), atol=1e-12)


def test_euler_order_is_intrinsic_like_bvh() -> None:
    # ZXY with z = x = 90 deg: R = Rz Rx Ry takes -Y to -Z (worked by hand).
    q = quat.from_euler("ZXY", np.deg2rad([90.0, 90.0, 0.0]))
    np.testing.assert_allclose(quat.apply(q, [0.0, -1.0, 0.0]), [0.0, 0.0, -1.0], atol=1e-12)
    back = quat.to_euler("ZXY", q)
    np.testing.assert_allclose(back, np.deg2rad([90.0, 90.0, 0.0]), atol=1e-9)


def test_slerp_endpoints_and_midpoint_angle() -> None:
    a = quat.identity()
    b = quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), np.pi / 2)
    np.testing.assert_allclose(quat.slerp(a, b, 0.0), a, atol=1e-12)
    np.testing.assert_allclose(quat.slerp(a, b, 1.0), b, atol=1e-12)
    assert abs(quat.angle(quat.slerp(a, b, 0.5)) - np.pi / 4) < 1e-12
    # The short way: -b is the same rotation.
    assert abs(quat.angle(quat.slerp(a, -b, 0.5)) - np.pi / 4) < 1e-12
