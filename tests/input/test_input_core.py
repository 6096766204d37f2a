"""samples, RejectCounter, rotations and calibration: shapes, goldens, invariants."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from sparring.server.input import calibration as cal
from sparring.server.input.checks import rotation_problem, unit_quaternion
from sparring.server.input.rejects import MAX_KEYS, RejectCounter
from sparring.server.input.rotations import is_rotation, matrix_to_quat, quat_to_matrix
from sparring.server.input.samples import (
    CharacterCommand,
    MarkersSample,
    OrderCommand,
    PoseSample,
)

# ---------------------------------------------------------------- samples


def test_pose_sample_copies_and_freezes_arrays() -> None:
    pos = np.array([1.0, 2.0, 3.0])
    sample = PoseSample("head", 1.5, pos, np.array([0.0, 0, 0, 1]), "osc")
    pos[0] = 99.0
    assert sample.pos_m.tolist() == [1.0, 2.0, 3.0]
    assert sample.quat.dtype == np.float64
    with pytest.raises(ValueError):
        sample.pos_m[0] = 5.0


@pytest.mark.parametrize(
    ("pos", "quat"),
    [([1.0, 2.0], [0, 0, 0, 1]), ([1.0, 2.0, 3.0], [0, 0, 1]), ([[1.0, 2.0, 3.0]], [0, 0, 0, 1])],
)
def test_pose_sample_rejects_wrong_shapes(pos: list[float], quat: list[float]) -> None:
    with pytest.raises(ValueError, match="shape"):
        PoseSample("head", 0.0, np.array(pos), np.array(quat), "osc")


def test_markers_sample_shapes_must_agree() -> None:
    ok = MarkersSample(0.0, np.zeros((2, 3)), np.array([1, 2]), np.ones(2), "dtrack")
    assert ok.ids.dtype == np.int64
    empty = MarkersSample(0.0, np.zeros((0, 3)), np.zeros(0, np.int64), np.zeros(0), "dtrack")
    assert empty.pos_m.shape == (0, 3)
    with pytest.raises(ValueError, match="ids"):
        MarkersSample(0.0, np.zeros((2, 3)), np.array([1]), np.ones(2), "dtrack")
    with pytest.raises(ValueError, match="pos_m"):
        MarkersSample(0.0, np.zeros((2, 2)), np.array([1, 2]), np.ones(2), "dtrack")


def test_commands_validate() -> None:
    assert OrderCommand("punch-right", "osc:127.0.0.1").order == "punch-right"
    with pytest.raises(ValueError):
        OrderCommand("kick", "osc")
    with pytest.raises(ValueError):
        CharacterCommand("", "osc")


# ---------------------------------------------------------------- RejectCounter


def test_reject_counter_counts_per_source_and_reason() -> None:
    rejects = RejectCounter()
    rejects.reject("osc", "garbage")
    rejects.reject("osc", "garbage", 2)
    rejects.reject("dtrack", "bad-datagram")
    assert rejects.count("osc") == 3
    assert rejects.count(reason="bad-datagram") == 1
    assert rejects.count("osc", "bad-datagram") == 0
    assert rejects.total() == 4
    assert rejects.snapshot() == {"osc": {"garbage": 3}, "dtrack": {"bad-datagram": 1}}


def test_reject_counter_is_bounded_and_thread_safe() -> None:
    rejects = RejectCounter()
    for i in range(MAX_KEYS + 50):
        rejects.reject("osc", f"reason-{i}")
    assert len(rejects.snapshot()["osc"]) <= MAX_KEYS + 1
    assert rejects.total() == MAX_KEYS + 50

    counter = RejectCounter()

    def hammer() -> None:
        for _ in range(2000):
            counter.reject("vrpn", "x")

    threads = [threading.Thread(target=hammer) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert counter.count("vrpn", "x") == 8000


# ---------------------------------------------------------------- rotations

rotations = st.integers(0, 2**32 - 1).map(lambda seed: Rotation.random(random_state=seed))


@given(rotations)
def test_matrix_to_quat_matches_scipy(rotation: Rotation) -> None:
    expected = rotation.as_quat()
    expected = -expected if expected[3] < 0 else expected
    np.testing.assert_allclose(matrix_to_quat(rotation.as_matrix()), expected, atol=1e-12)
    np.testing.assert_allclose(quat_to_matrix(rotation.as_quat()), rotation.as_matrix(), atol=1e-12)


@pytest.mark.parametrize(
    ("matrix", "quat"),
    [
        (np.eye(3), [0, 0, 0, 1]),
        (np.diag([1.0, -1.0, -1.0]), [1, 0, 0, 0]),  # 180 degrees about x
        (np.diag([-1.0, 1.0, -1.0]), [0, 1, 0, 0]),
        (np.diag([-1.0, -1.0, 1.0]), [0, 0, 1, 0]),
        ([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], [0, 0, np.sqrt(0.5), np.sqrt(0.5)]),
    ],
)
def test_matrix_to_quat_goldens(matrix: list[list[float]], quat: list[float]) -> None:
    np.testing.assert_allclose(matrix_to_quat(matrix), quat, atol=1e-15)


def test_matrix_to_quat_keeps_leading_axes() -> None:
    matrices = Rotation.random(12, random_state=3).as_matrix().reshape(3, 4, 3, 3)
    assert matrix_to_quat(matrices).shape == (3, 4, 4)
    assert is_rotation(matrices).shape == (3, 4)
    assert is_rotation(matrices).all()


def test_rotation_checks_reject_mirrors_and_scaling() -> None:
    assert not is_rotation(np.diag([1.0, 1.0, -1.0]))
    assert rotation_problem([1, 0, 0, 0, 1, 0, 0, 0, 1]) is None
    assert rotation_problem([1, 0, 0, 0, 1, 0, 0, 0, -1]) == "determinant is not +1 (a mirror)"
    assert rotation_problem([2, 0, 0, 0, 1, 0, 0, 0, 1]) == "columns are not orthonormal"


def test_unit_quaternion_tolerance() -> None:
    assert unit_quaternion([0, 0, 0, 1.01]) == (0, 0, 0, 1)
    assert unit_quaternion([0, 0, 0, 1.1]) is None
    assert unit_quaternion([0, 0, 0, 0]) is None
    assert unit_quaternion([float("nan"), 0, 0, 1]) is None


# ---------------------------------------------------------------- calibration


def test_dtrack_room_preset_is_right_handed_y_up_in_metres() -> None:
    room = cal.preset("dtrack-room")
    assert np.linalg.det(room.axes) == pytest.approx(1.0)
    # tracker up (+Z, mm) is world up (+Y, m); tracker +X stays +X; tracker +Y is world -Z
    np.testing.assert_allclose(room.positions([0, 0, 1000]), [0, 1, 0])
    np.testing.assert_allclose(room.positions([1000, 0, 0]), [1, 0, 0])
    np.testing.assert_allclose(room.positions([0, 1000, 0]), [0, 0, -1])
    # a turn about the tracker's vertical is the same turn about the world's vertical
    turn = Rotation.from_euler("z", 30, degrees=True)
    world = Rotation.from_quat(room.quaternions(turn.as_quat()))
    np.testing.assert_allclose(world.as_rotvec(), [0, np.radians(30), 0], atol=1e-12)


@settings(max_examples=60)
@given(
    rotations,
    rotations,
    st.sampled_from([1.0, 0.001]),
    arrays(np.float64, 3, elements=st.floats(-5, 5)),
    st.booleans(),
)
def test_calibration_maps_points_rotations_and_quaternions_consistently(
    axes: Rotation, body: Rotation, scale: float, offset: np.ndarray, mirror: bool
) -> None:
    C = axes.as_matrix() * (-1.0 if mirror else 1.0)
    calibration = cal.Calibration(axes=C, scale=scale, offset_m=offset)
    R_world = calibration.rotations(body.as_matrix())
    assert is_rotation(R_world)
    q_world = calibration.quaternions(body.as_quat())
    np.testing.assert_allclose(quat_to_matrix(q_world), R_world, atol=1e-12)
    # the body's rigid motion commutes with the calibration: map(R p + t) = R_w map(p) + t_w
    p, t = np.array([0.3, -0.2, 0.5]), np.array([1.0, 2.0, 3.0])
    lhs = calibration.positions(body.as_matrix() @ p + t)
    rhs = R_world @ (calibration.positions(p) - offset) + calibration.positions(t)
    np.testing.assert_allclose(lhs, rhs, atol=1e-12)


def test_calibration_vectorises_over_leading_axes() -> None:
    room = cal.DTRACK_ROOM
    points = np.arange(24.0).reshape(2, 4, 3)
    assert room.positions(points).shape == (2, 4, 3)
    np.testing.assert_allclose(room.positions(points)[1, 2], room.positions(points[1, 2]))
    assert room.quaternions(np.tile([0, 0, 0, 1.0], (5, 1))).shape == (5, 4)


def test_calibration_validation_and_config() -> None:
    with pytest.raises(ValueError, match="orthonormal"):
        cal.Calibration(axes=np.diag([1.0, 2.0, 1.0]))
    with pytest.raises(ValueError, match="scale"):
        cal.Calibration(scale=0.0)
    with pytest.raises(ValueError, match="unknown calibration preset"):
        cal.preset("optitrack")
    configured = cal.from_config({"preset": "dtrack-room", "offset_m": [0.0, 0.0, 2.0]})
    np.testing.assert_allclose(configured.positions([0, 0, 1000]), [0, 1, 2])
    with pytest.raises(ValueError, match="unknown calibration keys"):
        cal.from_config({"scale_m": 1})
    identity = cal.from_config({})
    assert identity.is_identity
    assert not configured.is_identity
