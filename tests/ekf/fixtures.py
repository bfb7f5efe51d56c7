"""Shared fixtures for the EKF tests: sensor specs with non-trivial mountings."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from smoother.config.loader import load_config
from smoother.config.model import Config, DepthSpec, DvlSpec, ImuSpec, MagSpec, Mounting
from smoother.config.packaged import packaged_vehicle_path
from smoother.rotations import R_to_quat_wxyz, rpy_to_R

FloatArray = NDArray[np.float64]


def falcon_config() -> Config:
    """The packaged Falcon configuration (vehicle and sensors)."""
    return load_config(packaged_vehicle_path("falcon"))


LAKE_FIELD_N = np.array([15661e-9, 1103e-9, 47978e-9])


def imu_spec() -> ImuSpec:
    """An MTi-class IMU mounted rotated and off the body origin."""
    return ImuSpec(
        rate_hz=100.0,
        mounting=Mounting(R_b_s=rpy_to_R(0.02, -0.03, 0.1), t_b_s=np.array([0.12, -0.05, 0.08])),
        gyro_noise_density=np.deg2rad(0.01),
        gyro_bias_random_walk=1e-5,
        gyro_bias_sigma=np.deg2rad(0.2),
        accel_noise_density=60e-6 * 9.81,
        accel_bias_random_walk=1e-4,
        accel_bias_sigma=0.02,
    )


def mag_spec() -> MagSpec:
    """A magnetometer in the IMU housing with mild hard and soft iron."""
    return MagSpec(
        rate_hz=100.0,
        mounting=Mounting(R_b_s=rpy_to_R(0.02, -0.03, 0.1)),
        noise_sigma=50e-9,
        field_n=LAKE_FIELD_N,
        hard_iron=np.array([1e-6, -2e-6, 0.5e-6]),
        soft_iron=np.array([[1.02, 0.01, 0.0], [0.01, 0.98, 0.0], [0.0, 0.0, 1.0]]),
    )


def dvl_spec() -> DvlSpec:
    """A DVL rotated 45 degrees about z, below and aft of the body origin."""
    return DvlSpec(
        rate_hz=8.0,
        mounting=Mounting(R_b_s=rpy_to_R(0.0, 0.0, np.pi / 4), t_b_s=np.array([-0.2, 0.1, 0.3])),
        noise_sigma=0.01,
    )


def depth_spec() -> DepthSpec:
    """A pressure sensor above and ahead of the body origin."""
    return DepthSpec(
        rate_hz=10.0,
        mounting=Mounting(t_b_s=np.array([0.3, 0.0, -0.2])),
        noise_sigma=20.0,
        water_density=1000.0,
        atmospheric_pressure=101325.0,
    )


def random_quaternion(rng: np.random.Generator) -> FloatArray:
    """A random unit quaternion (scalar first) with a general attitude."""
    R = rpy_to_R(*rng.uniform([-0.5, -0.5, -np.pi], [0.5, 0.5, np.pi]))
    return R_to_quat_wxyz(R)


def central_difference(
    fun: Callable[[FloatArray], FloatArray], x: FloatArray, step: float = 1e-6
) -> FloatArray:
    """Central-difference Jacobian of ``fun`` at ``x``, perturbing each component directly."""
    x = np.asarray(x, dtype=float)
    f0 = np.asarray(fun(x))
    J = np.zeros((f0.size, x.size))
    for i in range(x.size):
        dx = np.zeros_like(x)
        dx[i] = step
        J[:, i] = (np.asarray(fun(x + dx)).ravel() - np.asarray(fun(x - dx)).ravel()) / (2 * step)
    return J


def random_state(layout_n: int, slices: dict[str, slice], rng: np.random.Generator) -> FloatArray:
    """A random state: metres, ~1 m/s, ~0.5 m/s^2, any attitude, ~0.3 rad/s, small biases."""
    x = np.zeros(layout_n)
    scales = {
        "p_n": 20.0,
        "v_b": 1.0,
        "a_b": 0.5,
        "omega_b": 0.3,
        "alpha_b": 0.2,
        "b_g_imu": 0.01,
        "b_a_imu": 0.05,
    }
    for name, sl in slices.items():
        if name == "q_nb_wxyz":
            x[sl] = random_quaternion(rng)
        else:
            x[sl] = scales[name] * rng.standard_normal(sl.stop - sl.start)
    return x
