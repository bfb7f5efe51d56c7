"""Deterministic measurement models of the sensor suite (paper eqs. 32-35), without noise.

Frames: body ``b`` FRD, world ``n`` NED; each sensor ``s`` sits at the lever arm
``t_b_s`` (m, body frame) with ``R_s_b`` = ``mounting.R_s_b`` rotating body
vectors into the sensor frame. ``R_nb`` rotates body vectors into NED.

Batching: every function accepts one sample or a leading batch of ``N``
samples: rotations ``(3, 3)`` or ``(N, 3, 3)``, vectors ``(3,)`` or ``(N, 3)``
(any mix that broadcasts). Results have the matching leading shape. The
single-sample :func:`pressure` returns a float; :func:`pressure_batch` is its
array form.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smoother.config.model import DepthSpec, MagSpec, Mounting

FloatArray = NDArray[np.float64]


def accelerometer(  # noqa: PLR0917 (the measurement model takes the full state)
    R_nb: FloatArray,
    a_b: FloatArray,
    omega_b: FloatArray,
    omega_dot_b: FloatArray,
    mounting: Mounting,
    gravity: float,
) -> FloatArray:
    """Specific force at the IMU in its frame, m/s^2 (eq. 32 plus the Euler term).

    ``f_imu = R_imu_b (a_b - R_bn g_n + omega x (omega x t_b_imu) + omega_dot x t_b_imu)``
    with ``g_n = [0, 0, gravity]`` (NED) and ``a_b`` the inertial acceleration of
    the body origin in body axes (``v_b_dot + omega_b x v_b``, eq. 27b). A level
    vehicle at rest measures ``[0, 0, -gravity]``.
    """
    R = np.asarray(R_nb, dtype=float)
    omega = np.asarray(omega_b, dtype=float)
    t_b = np.asarray(mounting.t_b_s, dtype=float)
    gravity_b = gravity * R[..., 2, :]  # R_bn g_n = g (third row of R_nb)
    f_b = (
        np.asarray(a_b, dtype=float)
        - gravity_b
        + np.cross(omega, np.cross(omega, t_b))
        + np.cross(np.asarray(omega_dot_b, dtype=float), t_b)
    )
    return _to_sensor(f_b, mounting)


def gyroscope(omega_b: FloatArray, mounting: Mounting) -> FloatArray:
    """Angular rate in the IMU frame, ``R_imu_b omega_b`` (rad/s, eq. 33)."""
    return _to_sensor(np.asarray(omega_b, dtype=float), mounting)


def magnetometer(R_nb: FloatArray, spec: MagSpec) -> FloatArray:
    """Magnetic field in the magnetometer frame, tesla (eq. 34 with iron calibration).

    ``m = A R_mag_b R_bn m_n + b_hard`` with soft iron ``A``, hard iron ``b_hard``
    (T) and the local field ``m_n`` (T, NED) of ``spec``; the paper's eq. 34 is the
    ideal sensor (``A = I``, ``b_hard = 0``) on the normalised field.
    """
    field_b = np.asarray(spec.field_n, dtype=float) @ np.asarray(R_nb, dtype=float)  # R_bn m_n
    field_mag = _to_sensor(field_b, spec.mounting)
    result: FloatArray = field_mag @ np.asarray(spec.soft_iron, dtype=float).T + np.asarray(
        spec.hard_iron, dtype=float
    )
    return result


def dvl_velocity(
    v_b: FloatArray, omega_b: FloatArray, mounting: Mounting, scale_factor: float = 0.0
) -> FloatArray:
    """Bottom-track velocity in the DVL frame, m/s (eq. 35 with a scale error).

    ``(1 + scale_factor) R_dvl_b (v_b + omega_b x t_b_dvl)``; ``v_b`` is the
    velocity over ground of the body origin (body axes), not through the water.
    ``scale_factor`` is dimensionless (speed-of-sound error, e.g. 0.01 for 1 %).
    """
    v_at_dvl_b = np.asarray(v_b, dtype=float) + np.cross(
        np.asarray(omega_b, dtype=float), np.asarray(mounting.t_b_s, dtype=float)
    )
    result: FloatArray = (1.0 + scale_factor) * _to_sensor(v_at_dvl_b, mounting)
    return result


def pressure(p_n: FloatArray, R_nb: FloatArray, spec: DepthSpec, gravity: float) -> float:
    """Absolute pressure at the sensor, Pa: ``p_atm + rho g (p_n + R_nb t_b)_z``.

    ``p_n`` is the body origin in NED (m, z down from the surface), ``t_b`` the
    sensor's lever arm. One sample; see :func:`pressure_batch` for arrays.
    """
    return float(pressure_batch(p_n, R_nb, spec, gravity))


def pressure_batch(
    p_n: FloatArray, R_nb: FloatArray, spec: DepthSpec, gravity: float
) -> FloatArray:
    """:func:`pressure` for ``p_n`` (N, 3) and ``R_nb`` (N, 3, 3) (or broadcastable): (N,) Pa."""
    t_b = np.asarray(spec.mounting.t_b_s, dtype=float)
    depth = np.asarray(p_n, dtype=float)[..., 2] + np.asarray(R_nb, dtype=float)[..., 2, :] @ t_b
    result: FloatArray = spec.atmospheric_pressure + spec.water_density * gravity * depth
    return result


def depth_from_pressure(
    pressure_pa: ArrayLike,
    water_density: float,
    atmospheric_pressure: float,
    gravity: float,
) -> FloatArray:
    """Depth of the sensor below the surface, m (positive down): ``(p - p_atm) / (rho g)``.

    Elementwise; ``water_density`` kg/m^3, ``atmospheric_pressure`` Pa, ``gravity`` m/s^2.
    """
    result: FloatArray = (np.asarray(pressure_pa, dtype=float) - atmospheric_pressure) / (
        water_density * gravity
    )
    return result


def _to_sensor(x_b: FloatArray, mounting: Mounting) -> FloatArray:
    """``R_s_b x_b`` for (3,) or (N, 3) body vectors."""
    result: FloatArray = x_b @ np.asarray(mounting.R_s_b, dtype=float).T
    return result
