"""Process noise Q, measurement noise R and initial covariance P0 of both EKFs.

Everything a sensor datasheet gives comes from the configuration's sensor specs
(:class:`smoother.config.model.Sensors`); what describes the vehicle's motion or
the quality of its hydrodynamic model is in :class:`EkfTuning`, with defaults
for a Falcon-class ROV (docs/ekf.md gives how each value was chosen).

Measurement noise (per sample):

- accelerometer: ``sigma_a^2 I`` with ``sigma_a = accel_noise_density sqrt(rate)``;
  for the kinematic EKF plus ``sigma_alpha^2 R_imu_b (|r|^2 I - r r^T) R_imu_b^T``
  (``r = t_b_imu``): eq. 32 leaves out the angular-acceleration term
  ``omega_dot x r`` ("e_a also includes the unknown angular acceleration"), whose
  covariance this is for an isotropic angular acceleration of RMS ``sigma_alpha``
  (:attr:`EkfTuning.angular_acceleration_rms`). The hydrodynamic EKF carries the
  angular acceleration in its state and models the term.
- gyroscope: ``(gyro_noise_density sqrt(rate))^2 I``.
- magnetometer (normalised, eq. 34): ``(noise_sigma / |m_n|)^2 I``.
- DVL: the report's covariance when it has one, else ``noise_sigma^2 I``.
- depth: ``(noise_sigma / (rho g))^2``, m^2.

Process noise: :class:`~smoother.ekf.kinematic.KinematicNoise` (jerk and angular
acceleration densities of eq. 29, IMU bias random walks from the spec) and
:class:`~smoother.ekf.hydrodynamic.HydrodynamicNoise` (unmodelled acceleration
densities of eq. 24b, bias random walks).

Initial covariance: position, velocity, acceleration, attitude (roll/pitch and
yaw as a body rotation vector, mapped to the quaternion components) and angular
rate from :class:`EkfTuning`; IMU biases from the spec's turn-on sigmas.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import Config, ImuSpec
from smoother.config.tuning import EKF_TUNING
from smoother.ekf.attitude import quat_covariance_from_rotvec
from smoother.ekf.hydrodynamic import HydrodynamicNoise
from smoother.ekf.kinematic import KinematicNoise
from smoother.ekf.layout import StateLayout
from smoother.errors import ConfigError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class EkfTuning:
    """Motion, model-quality and initial-uncertainty settings (SI units).

    Motion (kinematic EKF, eq. 29): ``jerk_density`` m/s^3/sqrt(Hz),
    ``angular_acceleration_density`` rad/s^2/sqrt(Hz); ``angular_acceleration_rms``
    rad/s^2 sizes the unmodelled lever-arm term of eq. 32 (both EKFs).
    Model quality (hydrodynamic EKF, eq. 24b), per body axis:
    ``model_linear_density`` m/s^2/sqrt(Hz) (surge, sway, heave),
    ``model_angular_density`` rad/s^2/sqrt(Hz) (roll, pitch, yaw).
    Initial uncertainty: ``initial_position_sigma`` m (horizontal; the origin
    is the start), ``initial_velocity_sigma`` m/s (when no DVL report gives the
    initial velocity), ``initial_acceleration_sigma`` m/s^2,
    ``initial_roll_pitch_sigma`` and ``initial_yaw_sigma`` rad,
    ``initial_angular_rate_sigma`` rad/s, ``initial_angular_acceleration_sigma``
    rad/s^2 (hydrodynamic EKF). ``alignment_window_s``: seconds of
    IMU and magnetometer data averaged for the initial attitude. Every field is a key of
    the configuration's ``[ekf]`` table (:data:`smoother.config.tuning.EKF_TUNING`, which
    declares its range).
    """

    jerk_density: float = 0.05
    angular_acceleration_density: float = 0.05
    angular_acceleration_rms: float = 0.05
    model_linear_density: tuple[float, float, float] = (0.05, 0.05, 0.05)
    model_angular_density: tuple[float, float, float] = (0.1, 0.1, 0.1)
    initial_position_sigma: float = 0.05
    initial_velocity_sigma: float = 0.1
    initial_acceleration_sigma: float = 0.2
    initial_roll_pitch_sigma: float = float(np.deg2rad(2.0))
    initial_yaw_sigma: float = float(np.deg2rad(5.0))
    initial_angular_rate_sigma: float = 0.02
    initial_angular_acceleration_sigma: float = 0.1
    alignment_window_s: float = 0.5

    def __post_init__(self) -> None:
        EKF_TUNING.check(vars(self))  # the ranges the [ekf] table declares
        for name in ("model_linear_density", "model_angular_density"):
            if len(getattr(self, name)) != 3:
                raise ConfigError(f"EKF tuning: {name} needs one density per body axis (3)")


def kinematic_noise(imu: ImuSpec, tuning: EkfTuning) -> KinematicNoise:
    """Eq. 29's process noise: motion densities from ``tuning``, bias walks from the IMU."""
    return KinematicNoise(
        jerk_density=tuning.jerk_density,
        angular_acceleration_density=tuning.angular_acceleration_density,
        gyro_bias_random_walk=imu.gyro_bias_random_walk,
        accel_bias_random_walk=imu.accel_bias_random_walk,
    )


def hydrodynamic_noise(imu: ImuSpec, tuning: EkfTuning) -> HydrodynamicNoise:
    """Eq. 24b's process noise: model-error densities from ``tuning``, bias walks from the IMU."""
    return HydrodynamicNoise(
        linear_density=tuning.model_linear_density,
        angular_density=tuning.model_angular_density,
        gyro_bias_random_walk=imu.gyro_bias_random_walk,
        accel_bias_random_walk=imu.accel_bias_random_walk,
    )


@dataclass(frozen=True)
class MeasurementNoise:
    """Per-sample measurement covariances (see the module docstring)."""

    accelerometer: FloatArray  # (3, 3), (m/s^2)^2
    gyroscope: FloatArray  # (3, 3), (rad/s)^2
    magnetometer: FloatArray | None  # (3, 3), dimensionless (unit vector)
    dvl: FloatArray | None  # (3, 3), (m/s)^2, used when a report has no covariance
    depth: FloatArray | None  # (1, 1), m^2


def measurement_noise(
    config: Config, tuning: EkfTuning, *, angular_acceleration_in_state: bool
) -> MeasurementNoise:
    """R of every configured sensor; the accelerometer's lever-arm term only when the
    state does not carry the angular acceleration (the kinematic EKF)."""
    sensors = config.sensors
    imu = sensors.imu
    accel = imu.accel_sigma**2 * np.eye(3)
    if not angular_acceleration_in_state:
        r = np.asarray(imu.mounting.t_b_s, dtype=float)
        lever = float(r @ r) * np.eye(3) - np.outer(r, r)
        R_imu_b = imu.mounting.R_s_b
        accel = accel + tuning.angular_acceleration_rms**2 * (R_imu_b @ lever @ R_imu_b.T)
    mag = None
    if sensors.mag is not None:
        field_norm = float(np.linalg.norm(sensors.mag.field_n))
        if field_norm <= 0.0:
            raise ConfigError("sensors.magnetometer.field_n must not be zero")
        mag = (sensors.mag.noise_sigma / field_norm) ** 2 * np.eye(3)
    dvl = None if sensors.dvl is None else sensors.dvl.noise_sigma**2 * np.eye(3)
    depth = None
    if sensors.depth is not None:
        depth = np.array([[sensors.depth.depth_sigma(config.vehicle.gravity) ** 2]])
    return MeasurementNoise(
        accelerometer=accel,
        gyroscope=imu.gyro_sigma**2 * np.eye(3),
        magnetometer=mag,
        dvl=dvl,
        depth=depth,
    )


def initial_covariance(
    layout: StateLayout,
    q_nb_wxyz: FloatArray,
    config: Config,
    tuning: EkfTuning,
    *,
    velocity_sigma: float,
    depth_sigma: float,
) -> FloatArray:
    """P0 (n, n): independent blocks; the attitude block is tangent at ``q_nb_wxyz``.

    ``velocity_sigma`` (m/s) and ``depth_sigma`` (m) depend on how the initial
    state was found (a DVL report, a depth sample), so the caller gives them.
    """
    P = np.zeros((layout.n, layout.n))
    p = layout.p.start
    P[p, p] = P[p + 1, p + 1] = tuning.initial_position_sigma**2
    P[p + 2, p + 2] = depth_sigma**2
    P[layout.v, layout.v] = velocity_sigma**2 * np.eye(3)
    P[layout.a, layout.a] = tuning.initial_acceleration_sigma**2 * np.eye(3)
    P[layout.omega, layout.omega] = tuning.initial_angular_rate_sigma**2 * np.eye(3)
    if layout.alpha is not None:
        P[layout.alpha, layout.alpha] = tuning.initial_angular_acceleration_sigma**2 * np.eye(3)
    # roll/pitch/yaw errors are about the body axes to first order at small tilt
    cov_theta_b = np.diag([tuning.initial_roll_pitch_sigma**2] * 2 + [tuning.initial_yaw_sigma**2])
    P[layout.q, layout.q] = quat_covariance_from_rotvec(q_nb_wxyz, cov_theta_b)
    imu = config.sensors.imu
    if layout.b_g is not None and layout.b_a is not None:
        P[layout.b_g, layout.b_g] = imu.gyro_bias_sigma**2 * np.eye(3)
        P[layout.b_a, layout.b_a] = imu.accel_bias_sigma**2 * np.eye(3)
    return P
