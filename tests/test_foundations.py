"""Rotations, frame conversions, the event merge, atomic outputs and TUM files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from smoother.errors import OutputError
from smoother.output import atomic_output_dir
from smoother.quaternions import multiply
from smoother.rotations import (
    R_FLU_FRD,
    R_to_quat_wxyz,
    R_to_rpy,
    quat_wxyz_to_R,
    quat_wxyz_to_R_d_q,
    rpy_to_R,
    wrap_angle,
    wxyz_to_xyzw,
    xyzw_to_wxyz,
)
from smoother.streams import EventKind, ImuSamples, SensorData, ThrusterInputs
from smoother.tum import read_tum, write_tum
from tests.rotation_helpers import rotation_polynomial

rng = np.random.default_rng(7)


def random_quat() -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def test_quaternion_matrix_round_trip_and_product() -> None:
    for _ in range(20):
        q = random_quat()
        R = quat_wxyz_to_R(q)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        q2 = R_to_quat_wxyz(R)
        assert min(np.linalg.norm(q2 - q), np.linalg.norm(q2 + q)) < 1e-12
        p = random_quat()
        np.testing.assert_allclose(
            quat_wxyz_to_R(multiply(p, q)), quat_wxyz_to_R(p) @ R, atol=1e-12
        )


def test_rotation_derivative_against_central_differences() -> None:
    q = random_quat()
    analytic = quat_wxyz_to_R_d_q(q)
    h = 1e-6
    for k in range(4):
        dq = np.zeros(4)
        dq[k] = h
        numeric = (rotation_polynomial(q + dq) - rotation_polynomial(q - dq)) / (2 * h)
        np.testing.assert_allclose(analytic[:, :, k], numeric, atol=1e-8)


def test_euler_round_trip_wrap_and_reorder() -> None:
    rpy = np.array([0.3, -0.4, 2.9])
    np.testing.assert_allclose(R_to_rpy(rpy_to_R(*rpy)), rpy, atol=1e-12)
    assert wrap_angle(np.pi + 0.1) == pytest.approx(-np.pi + 0.1)
    q = random_quat()
    np.testing.assert_allclose(xyzw_to_wxyz(wxyz_to_xyzw(q)), q)


def test_ros_body_frame_constant() -> None:
    # FLU left is FRD starboard negated.
    np.testing.assert_allclose(R_FLU_FRD @ [0.0, 1.0, 0.0], [0.0, -1.0, 0.0])
    np.testing.assert_allclose(R_FLU_FRD @ R_FLU_FRD, np.eye(3))


def test_events_are_time_ordered_with_inputs_first_on_ties() -> None:
    imu = ImuSamples(
        t_ns=np.array([0, 10, 20], dtype=np.int64),
        f_imu=np.zeros((3, 3)),
        omega_imu=np.zeros((3, 3)),
    )
    thrusters = ThrusterInputs(t_ns=np.array([10, 15], dtype=np.int64), u=np.zeros((2, 5)))
    events = list(SensorData(imu=imu, thrusters=thrusters).events())
    assert [(t, k) for t, k, _ in events] == [
        (0, EventKind.IMU),
        (10, EventKind.THRUSTERS),
        (10, EventKind.IMU),
        (15, EventKind.THRUSTERS),
        (20, EventKind.IMU),
    ]
    assert [i for _, _, i in events] == [0, 0, 1, 1, 2]


def test_atomic_output_dir_leaves_nothing_on_failure(tmp_path: Path) -> None:
    target = tmp_path / "out"
    with pytest.raises(RuntimeError), atomic_output_dir(target) as staging:
        (staging / "half.txt").write_text("x")
        raise RuntimeError("boom")
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []
    with atomic_output_dir(target) as staging:
        (staging / "done.txt").write_text("x")
    assert (target / "done.txt").read_text() == "x"
    with pytest.raises(OutputError, match="exists already"), atomic_output_dir(target):
        pass


def test_tum_round_trip(tmp_path: Path) -> None:
    t_ns = np.array([1_700_000_000_000_000_000, 1_700_000_000_123_456_789], dtype=np.int64)
    p_n = rng.normal(size=(2, 3))
    q = np.array([random_quat(), random_quat()])
    q[q[:, 0] < 0] *= -1
    write_tum(tmp_path / "a.tum", t_ns, p_n, q)
    back = read_tum(tmp_path / "a.tum")
    np.testing.assert_array_equal(back.t_ns, t_ns)
    np.testing.assert_allclose(back.p_n, p_n, atol=1e-6)
    np.testing.assert_allclose(back.q_nb_wxyz, q, atol=1e-9)
