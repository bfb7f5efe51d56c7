"""Deterministic sensor models (eqs. 32-35) against kinematics differentiated numerically."""

from __future__ import annotations

import numpy as np
import pytest

from smoother.config.model import DepthSpec, MagSpec, Mounting
from smoother.rotations import rpy_to_R
from smoother.sensors import (
    accelerometer,
    depth_from_pressure,
    dvl_velocity,
    gyroscope,
    magnetometer,
    pressure,
    pressure_batch,
)

FloatArray = np.ndarray
GRAVITY = 9.81
FIELD_N = np.array([15661.0, 1103.0, 47978.0]) * 1e-9  # T, Lake Vaettern (paper)
MOUNTING = Mounting(R_b_s=rpy_to_R(0.1, -0.2, 2.0), t_b_s=np.array([0.3, -0.1, 0.2]))


def _depth_spec(mounting: Mounting) -> DepthSpec:
    return DepthSpec(
        rate_hz=10.0,
        mounting=mounting,
        noise_sigma=50.0,
        water_density=1025.0,
        atmospheric_pressure=101325.0,
    )


def _mag_spec(soft_iron: FloatArray, hard_iron: FloatArray) -> MagSpec:
    return MagSpec(
        rate_hz=100.0,
        mounting=MOUNTING,
        noise_sigma=50e-9,
        field_n=FIELD_N,
        hard_iron=hard_iron,
        soft_iron=soft_iron,
    )


# A smooth pose trajectory: body origin p_n(t) (m, NED) and attitude R_nb(t).
def _p_n(t: float) -> FloatArray:
    return np.array([2.0 * np.sin(0.7 * t), np.cos(0.3 * t), 5.0 + 0.05 * t * t])


def _R_nb(t: float) -> FloatArray:
    return rpy_to_R(0.3 * np.sin(1.1 * t), 0.2 * np.cos(0.9 * t), 0.5 * t + 0.1 * np.sin(2 * t))


def _omega_b(t: float, h: float = 1e-5) -> FloatArray:
    """omega_b from S(omega_b) = R_bn R_nb_dot (central differences)."""
    S = _R_nb(t).T @ (_R_nb(t + h) - _R_nb(t - h)) / (2 * h)
    return np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]]) / 2.0


def _kinematics(t: float) -> dict[str, FloatArray]:
    h = 1e-3
    R = _R_nb(t)
    p_dot = (_p_n(t + h) - _p_n(t - h)) / (2 * h)
    p_ddot = (_p_n(t + h) - 2 * _p_n(t) + _p_n(t - h)) / h**2
    return {
        "R_nb": R,
        "v_b": R.T @ p_dot,
        "a_b": R.T @ p_ddot,
        "omega_b": _omega_b(t),
        "omega_dot_b": (_omega_b(t + h) - _omega_b(t - h)) / (2 * h),
    }


def _sensor_point(t: float, t_b: FloatArray) -> FloatArray:
    point: FloatArray = _p_n(t) + _R_nb(t) @ t_b
    return point


@pytest.mark.parametrize("t", [0.37, 2.1, 5.4])
def test_accelerometer_is_the_specific_force_at_the_sensor_point(t: float) -> None:
    """f_imu = R_imu_b R_bn (d^2/dt^2 (p_n + R_nb t_b) - g_n), differentiated numerically."""
    h = 1e-3
    t_b = MOUNTING.t_b_s
    p_ddot_imu = _sensor_point(t + h, t_b) - 2 * _sensor_point(t, t_b) + _sensor_point(t - h, t_b)
    p_ddot_imu /= h**2
    k = _kinematics(t)
    expected = MOUNTING.R_s_b @ k["R_nb"].T @ (p_ddot_imu - np.array([0.0, 0.0, GRAVITY]))
    f = accelerometer(k["R_nb"], k["a_b"], k["omega_b"], k["omega_dot_b"], MOUNTING, GRAVITY)
    np.testing.assert_allclose(f, expected, atol=1e-5)


def test_level_accelerometer_at_rest_measures_minus_gravity_on_z() -> None:
    zero = np.zeros(3)
    f = accelerometer(np.eye(3), zero, zero, zero, Mounting(), GRAVITY)
    np.testing.assert_allclose(f, [0.0, 0.0, -GRAVITY], atol=1e-15)
    starboard_down = accelerometer(rpy_to_R(np.pi / 2, 0.0, 0.0), zero, zero, zero, Mounting(), 9.8)
    np.testing.assert_allclose(starboard_down, [0.0, -9.8, 0.0], atol=1e-12)


def test_accelerometer_lever_arm_terms() -> None:
    """Centripetal omega x (omega x t) and Euler omega_dot x t at an IMU 1 m ahead."""
    mounting = Mounting(t_b_s=np.array([1.0, 0.0, 0.0]))
    zero = np.zeros(3)
    spinning = accelerometer(np.eye(3), zero, np.array([0.0, 0.0, 2.0]), zero, mounting, 0.0)
    np.testing.assert_allclose(spinning, [-4.0, 0.0, 0.0], atol=1e-12)
    spinning_up = accelerometer(np.eye(3), zero, zero, np.array([0.0, 0.0, 3.0]), mounting, 0.0)
    np.testing.assert_allclose(spinning_up, [0.0, 3.0, 0.0], atol=1e-12)


def test_gyroscope_rotates_the_rate_into_the_sensor() -> None:
    omega_b = np.array([0.1, -0.2, 0.3])
    np.testing.assert_allclose(gyroscope(omega_b, MOUNTING), MOUNTING.R_b_s.T @ omega_b)
    np.testing.assert_allclose(gyroscope(omega_b, Mounting()), omega_b)


@pytest.mark.parametrize("t", [0.37, 2.1, 5.4])
def test_dvl_is_the_velocity_of_the_sensor_point(t: float) -> None:
    h = 1e-4
    t_b = MOUNTING.t_b_s
    v_dvl_n = (_sensor_point(t + h, t_b) - _sensor_point(t - h, t_b)) / (2 * h)
    k = _kinematics(t)
    expected = MOUNTING.R_s_b @ k["R_nb"].T @ v_dvl_n
    np.testing.assert_allclose(dvl_velocity(k["v_b"], k["omega_b"], MOUNTING), expected, atol=1e-6)


def test_dvl_lever_arm_and_scale_factor() -> None:
    mounting = Mounting(t_b_s=np.array([1.0, 0.0, 0.0]))
    yawing = dvl_velocity(np.zeros(3), np.array([0.0, 0.0, 0.5]), mounting)
    np.testing.assert_allclose(yawing, [0.0, 0.5, 0.0], atol=1e-15)  # omega x t: to starboard
    v_b = np.array([1.0, 0.2, -0.1])
    scaled = dvl_velocity(v_b, np.zeros(3), Mounting(), scale_factor=0.01)
    np.testing.assert_allclose(scaled, 1.01 * v_b)


def test_ideal_magnetometer_is_the_field_in_body_axes() -> None:
    spec = MagSpec(rate_hz=100.0, mounting=Mounting(), noise_sigma=50e-9, field_n=FIELD_N)
    np.testing.assert_allclose(magnetometer(np.eye(3), spec), FIELD_N)
    R_nb = rpy_to_R(0.2, -0.3, 1.1)
    np.testing.assert_allclose(magnetometer(R_nb, spec), R_nb.T @ FIELD_N, atol=1e-20)
    # Heading east: the body x axis points east, so it reads the east component.
    east = magnetometer(rpy_to_R(0.0, 0.0, np.pi / 2), spec)
    np.testing.assert_allclose(east, [FIELD_N[1], -FIELD_N[0], FIELD_N[2]], atol=1e-18)


def test_magnetometer_applies_mounting_soft_and_hard_iron() -> None:
    soft = np.array([[1.05, 0.02, 0.0], [0.02, 0.97, 0.01], [0.0, 0.01, 1.01]])
    hard = np.array([2e-6, -1e-6, 0.5e-6])
    R_nb = rpy_to_R(0.2, -0.3, 1.1)
    expected = soft @ MOUNTING.R_s_b @ R_nb.T @ FIELD_N + hard
    np.testing.assert_allclose(magnetometer(R_nb, _mag_spec(soft, hard)), expected, atol=1e-20)


def test_pressure_and_depth_round_trip_with_the_lever_arm() -> None:
    mounting = Mounting(t_b_s=np.array([0.2, -0.1, 0.5]))
    spec = _depth_spec(mounting)
    p_n = np.array([3.0, -2.0, 12.5])
    R_nb = rpy_to_R(0.3, 0.2, -1.0)
    p = pressure(p_n, R_nb, spec, GRAVITY)
    assert isinstance(p, float)
    depth = depth_from_pressure(p, spec.water_density, spec.atmospheric_pressure, GRAVITY)
    assert float(depth) == pytest.approx(p_n[2] + (R_nb @ mounting.t_b_s)[2], rel=1e-12)
    level = pressure(p_n, np.eye(3), _depth_spec(Mounting()), GRAVITY)
    assert level == pytest.approx(101325.0 + 1025.0 * GRAVITY * 12.5, rel=1e-12)
    # Rolled 90 deg, a sensor 0.5 m below the origin sits at the origin's depth.
    rolled = pressure(
        p_n, rpy_to_R(np.pi / 2, 0, 0), _depth_spec(Mounting(t_b_s=np.array([0, 0, 0.5]))), GRAVITY
    )
    assert rolled == pytest.approx(level, rel=1e-12)


def test_batches_equal_sample_by_sample() -> None:
    rng = np.random.default_rng(9)
    n = 6
    R_nb = np.array([rpy_to_R(*rng.uniform(-1.0, 1.0, 3)) for _ in range(n)])
    a_b, omega_b, omega_dot_b, v_b, p_n = (rng.normal(size=(n, 3)) for _ in range(5))
    mag = _mag_spec(np.diag([1.02, 0.98, 1.0]), np.array([1e-6, 0.0, -2e-6]))
    depth = _depth_spec(MOUNTING)

    batched = {
        "accelerometer": accelerometer(R_nb, a_b, omega_b, omega_dot_b, MOUNTING, GRAVITY),
        "gyroscope": gyroscope(omega_b, MOUNTING),
        "magnetometer": magnetometer(R_nb, mag),
        "dvl": dvl_velocity(v_b, omega_b, MOUNTING, scale_factor=0.003),
        "pressure": pressure_batch(p_n, R_nb, depth, GRAVITY),
    }
    single = {
        "accelerometer": [
            accelerometer(R_nb[i], a_b[i], omega_b[i], omega_dot_b[i], MOUNTING, GRAVITY)
            for i in range(n)
        ],
        "gyroscope": [gyroscope(omega_b[i], MOUNTING) for i in range(n)],
        "magnetometer": [magnetometer(R_nb[i], mag) for i in range(n)],
        "dvl": [dvl_velocity(v_b[i], omega_b[i], MOUNTING, scale_factor=0.003) for i in range(n)],
        "pressure": [pressure(p_n[i], R_nb[i], depth, GRAVITY) for i in range(n)],
    }
    for name, values in batched.items():
        assert values.shape[0] == n, name
        np.testing.assert_allclose(values, np.array(single[name]), rtol=1e-14, atol=1e-20)
    depths = depth_from_pressure(batched["pressure"], 1025.0, 101325.0, GRAVITY)
    np.testing.assert_allclose(
        depths, p_n[:, 2] + np.einsum("nj,j->n", R_nb[:, 2, :], MOUNTING.t_b_s), rtol=1e-12
    )
