"""White sensor noise (and IMU biases) exactly as the configuration's specs describe them.

The consistency tests run the simulator with perfect sensors and add the noise
here, so that the data hold exactly the errors the filters model: white noise of
the configured sigmas on every sensor, and, for the extended mode, IMU turn-on
biases with random walks. (The simulator's realistic DVL also has scale and
mounting errors and outliers, which no state of the paper's filters models.)
"""

from __future__ import annotations

import dataclasses

import numpy as np

from smoother.config.model import Config
from smoother.streams import SensorData


@dataclasses.dataclass(frozen=True)
class ImuBias:
    """The biases that were added: per IMU sample, IMU frame (rad/s, m/s^2)."""

    gyro: np.ndarray
    accel: np.ndarray


def add_sensor_noise(
    data: SensorData, config: Config, seed: int, *, imu_biases: bool
) -> tuple[SensorData, ImuBias]:
    """``data`` plus white noise of the configured sigmas (and IMU biases if asked)."""
    rng = np.random.default_rng(seed)
    s = config.sensors
    imu = data.imu
    n = len(imu)
    gyro_bias = np.zeros((n, 3))
    accel_bias = np.zeros((n, 3))
    if imu_biases:
        dt = np.diff(imu.t_ns, prepend=imu.t_ns[0]) * 1e-9
        steps_g = s.imu.gyro_bias_random_walk * np.sqrt(dt)[:, None] * rng.standard_normal((n, 3))
        steps_a = s.imu.accel_bias_random_walk * np.sqrt(dt)[:, None] * rng.standard_normal((n, 3))
        gyro_bias = s.imu.gyro_bias_sigma * rng.standard_normal(3) + np.cumsum(steps_g, axis=0)
        accel_bias = s.imu.accel_bias_sigma * rng.standard_normal(3) + np.cumsum(steps_a, axis=0)
    noisy_imu = dataclasses.replace(
        imu,
        f_imu=imu.f_imu + accel_bias + s.imu.accel_sigma * rng.standard_normal((n, 3)),
        omega_imu=imu.omega_imu + gyro_bias + s.imu.gyro_sigma * rng.standard_normal((n, 3)),
    )
    out = dataclasses.replace(data, imu=noisy_imu, source=f"{data.source} + noise seed {seed}")
    if data.mag is not None and s.mag is not None:
        m = data.mag.m_mag + s.mag.noise_sigma * rng.standard_normal(data.mag.m_mag.shape)
        out = dataclasses.replace(out, mag=dataclasses.replace(data.mag, m_mag=m))
    if data.dvl is not None and s.dvl is not None:
        v = data.dvl.v_dvl + s.dvl.noise_sigma * rng.standard_normal(data.dvl.v_dvl.shape)
        cov = np.broadcast_to(s.dvl.noise_sigma**2 * np.eye(3), data.dvl.cov_dvl.shape).copy()
        out = dataclasses.replace(out, dvl=dataclasses.replace(data.dvl, v_dvl=v, cov_dvl=cov))
    if data.depth is not None and s.depth is not None:
        sigma = s.depth.depth_sigma(config.vehicle.gravity)
        d = data.depth.depth + sigma * rng.standard_normal(data.depth.depth.shape)
        out = dataclasses.replace(out, depth=dataclasses.replace(data.depth, depth=d))
    return out, ImuBias(gyro=gyro_bias, accel=accel_bias)
