"""Preintegrated IMU factor (GTSAM ``CombinedImuFactor``, NED).

Measurement model (IMU frame ``imu``, mounted at ``(R_b_imu, t_b_imu)``)::

    f_imu     = R_imu_b (a_b - R_nb^T g_n + omega_b x (omega_b x t_b_imu)) + b_a + n_a
    omega_imu = R_imu_b omega_b + b_g + n_g

with ``g_n = [0, 0, +g]`` (NED: gravity points down) and the biases ``b_a``
(m/s^2), ``b_g`` (rad/s) in the IMU frame. GTSAM subtracts the bias estimate
from the raw sample, rotates it into the body with ``body_P_sensor`` and removes
the centripetal lever-arm term, then integrates on the manifold. The
``CombinedImuFactor`` also carries the bias random walk between keyframes.

All factors here are built-in C++ factors, so they cost nothing extra inside
iSAM2 (no Python callback).
"""

from __future__ import annotations

import gtsam
import numpy as np
from numpy.typing import NDArray

from factors._linalg import FloatArray, as_rotation, as_vector, positive
from factors.keys import KeyframeKeys
from factors.zoh import hold_window


def make_preintegration_params(
    *,
    gyro_noise_density: float,
    accel_noise_density: float,
    gyro_bias_random_walk: float,
    accel_bias_random_walk: float,
    R_b_imu: FloatArray,
    t_b_imu: FloatArray,
    gravity: float = 9.81,
    integration_sigma: float = 1e-4,
) -> gtsam.PreintegrationCombinedParams:
    """``PreintegrationCombinedParams`` for a NED world (``MakeSharedD``) from plain numbers.

    All noise figures are continuous-time densities (not per-sample sigmas):

    - ``gyro_noise_density``: gyro white noise, rad/s/sqrt(Hz).
    - ``accel_noise_density``: accelerometer white noise, m/s^2/sqrt(Hz).
    - ``gyro_bias_random_walk``: gyro bias random walk, rad/s^2/sqrt(Hz) (rad/s/sqrt(s)).
    - ``accel_bias_random_walk``: accelerometer bias random walk, m/s^3/sqrt(Hz).
    - ``integration_sigma``: position-integration noise density, m/s/sqrt(Hz)
      (GTSAM's ``integrationCovariance = integration_sigma^2 I``).

    ``R_b_imu`` (3x3) and ``t_b_imu`` (m) place the IMU in the body:
    ``body_P_sensor = Pose3(R_b_imu, t_b_imu)``. ``gravity`` in m/s^2.
    """
    densities = {
        "gyro_noise_density": gyro_noise_density,
        "accel_noise_density": accel_noise_density,
        "gyro_bias_random_walk": gyro_bias_random_walk,
        "accel_bias_random_walk": accel_bias_random_walk,
        "integration_sigma": integration_sigma,
        "gravity": gravity,
    }
    checked = {name: positive(value, name) for name, value in densities.items()}
    params = gtsam.PreintegrationCombinedParams.MakeSharedD(checked["gravity"])
    eye = np.eye(3)
    params.setGyroscopeCovariance(checked["gyro_noise_density"] ** 2 * eye)
    params.setAccelerometerCovariance(checked["accel_noise_density"] ** 2 * eye)
    params.setBiasOmegaCovariance(checked["gyro_bias_random_walk"] ** 2 * eye)
    params.setBiasAccCovariance(checked["accel_bias_random_walk"] ** 2 * eye)
    params.setIntegrationCovariance(checked["integration_sigma"] ** 2 * eye)
    params.setBodyPSensor(
        gtsam.Pose3(gtsam.Rot3(as_rotation(R_b_imu, "R_b_imu")), as_vector(t_b_imu, 3, "t_b_imu"))
    )
    return params


def preintegrate(
    params: gtsam.PreintegrationCombinedParams,
    t_ns: NDArray[np.int64],
    f_imu: FloatArray,
    omega_imu: FloatArray,
    *,
    t_start_ns: int,
    t_end_ns: int,
    bias: gtsam.imuBias.ConstantBias,
    sample_t_ns: NDArray[np.int64] | None = None,
) -> gtsam.PreintegratedCombinedMeasurements:
    """Preintegrate the IMU samples over the keyframe interval ``[t_start_ns, t_end_ns)``.

    ``t_ns`` (int64 ns, sorted), ``f_imu`` (N, 3) specific force in the IMU frame
    (m/s^2) and ``omega_imu`` (N, 3) angular rate in the IMU frame (rad/s) may be
    a whole mission. Each sample is held constant from its ``t_ns`` until the next
    one (zero-order hold, :mod:`factors.zoh`); the samples straddling the two
    keyframe times are split there, so consecutive intervals integrate every
    instant exactly once. ``bias`` is the linearisation point of the bias
    (IMU frame).

    ``sample_t_ns`` (N,) are the instants the samples were measured when a sample
    starts to hold before it (a centred hold). GTSAM rotates each held specific
    force by the attitude at the start of its piece ``t_a``, while the sample is
    the specific force in the IMU frame at ``t_m``; the navigation-frame integrand
    ``R_n_imu(t) f(t) = a_n - g_n`` is the smooth one, so the sample enters as
    ``R_n_imu(t_a) Exp((omega - b_g) (t_m - t_a)) f``: rotated by the gyro's turn
    from the piece start to its instant. Without it, a vehicle pitching at ``q``
    tilts gravity's reaction by ``q (t_m - t_a)`` (at 1 rad/s and 5 ms, 0.05 m/s^2
    of false horizontal acceleration), which a mission whose pitch follows its
    speed changes turns into a DVL scale error (measured: 0.15-0.5 % on the
    simulator's identification missions).
    """
    count = np.shape(t_ns)[0] if np.ndim(t_ns) == 1 else -1
    for name, samples in (("f_imu", f_imu), ("omega_imu", omega_imu)):
        if np.shape(samples) != (count, 3):
            raise ValueError(
                f"{name} must have shape ({count}, 3) to match t_ns, got {np.shape(samples)}"
            )
    window = hold_window(t_ns, t_start_ns, t_end_ns)
    forces = np.asarray(f_imu[window.first : window.stop], dtype=np.float64)
    rates = np.asarray(omega_imu[window.first : window.stop], dtype=np.float64)
    if sample_t_ns is not None:
        piece_start_ns = np.asarray(t_ns[window.first : window.stop], dtype=np.int64).copy()
        piece_start_ns[0] = max(int(piece_start_ns[0]), int(t_start_ns))
        lead_ns = sample_t_ns[window.first : window.stop] - piece_start_ns
        lead_s = lead_ns.astype(np.float64) * 1e-9
        forces = rotate_by_rates(forces, (rates - bias.gyroscope()) * lead_s[:, None])
    pim = gtsam.PreintegratedCombinedMeasurements(params, bias)
    for force, rate, dt in zip(forces, rates, window.durations_s, strict=True):
        pim.integrateMeasurement(force, rate, float(dt))
    return pim


def rotate_by_rates(vectors: FloatArray, angles: FloatArray) -> FloatArray:
    """``Exp(phi_k) x_k`` (N, 3) for rotation vectors ``phi_k`` (N, 3, rad), Rodrigues:
    ``x + sin(a)/a phi x x + (1 - cos(a))/a^2 phi x (phi x x)``, ``a = |phi|``."""
    a = np.linalg.norm(angles, axis=1)
    small = a < 1e-8
    safe = np.where(small, 1.0, a)
    first = np.where(small, 1.0, np.sin(safe) / safe)[:, None]
    second = np.where(small, 0.5, (1.0 - np.cos(safe)) / safe**2)[:, None]
    cross = np.cross(angles, vectors)
    result: FloatArray = vectors + first * cross + second * np.cross(angles, cross)
    return result


def combined_imu_factor(
    pim: gtsam.PreintegratedCombinedMeasurements, keys_i: KeyframeKeys, keys_j: KeyframeKeys
) -> gtsam.CombinedImuFactor:
    """``CombinedImuFactor`` between keyframes i and j (pose, velocity and bias keys)."""
    return gtsam.CombinedImuFactor(
        keys_i.pose, keys_i.velocity, keys_j.pose, keys_j.velocity, keys_i.bias, keys_j.bias, pim
    )
