"""Measurement models ``y = h(x) + e`` of paper section V, with analytic Jacobians.

Each model is built once for a :class:`~smoother.ekf.layout.StateLayout` and a
sensor mounting (``R_s_b`` body to sensor, lever arm ``t_b_s`` in metres) and
evaluates ``h(x)`` and ``H = dh/dx`` (paper eq. 39) for either EKF. Rotations
use the polynomial ``R(q)`` of :mod:`smoother.ekf.attitude`. Each model declares the
sensor it reads (``sensor``, the name of its innovation log), the dimension of its
measurement (``dim``) and the degrees of freedom of its NIS (``nis_dof``, those of
its chi-square gate); the runner (:mod:`smoother.ekf.runner`) builds its measurement
channels from these.

- accelerometer, eq. 32 (plus ``b_a_imu`` in extended mode), m/s^2:
  ``h = R_imu_b (a_b - R_bn g_n + omega_b x (omega_b x t_b_imu)) + b_a``, ``g_n = [0, 0, g]``,
  plus ``R_imu_b (alpha_b x t_b_imu)`` when the state carries the angular acceleration
  (the hydrodynamic EKF); otherwise that term is measurement noise, as in the paper
  (:mod:`smoother.ekf.tuning` sizes it).
- gyroscope, eq. 33 (plus ``b_g_imu``), rad/s: ``h = R_imu_b omega_b + b_g``.
- magnetometer, eq. 34, normalised as in the paper (dimensionless):
  ``h = R_mag_b R_bn m_n / |m_n|``; the measurement is calibrated
  (``A^-1 (m - b_hard)``) and normalised by :meth:`MagnetometerModel.prepare`.
  Normalising makes heading insensitive to errors in the field's magnitude; the
  normalised measurement has two informative directions (its NIS has ~2 dof).
- DVL, eq. 35, m/s: ``h = R_dvl_b (v_b + omega_b x t_b_dvl)`` (velocity over ground).
- depth, m, positive down: ``h = e_z^T (p_n + R_nb t_b_depth)`` (the sensor's depth).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import DepthSpec, DvlSpec, ImuSpec, MagSpec
from smoother.ekf import kernels
from smoother.ekf.layout import StateLayout
from smoother.rotations import skew

FloatArray = NDArray[np.float64]


class AccelerometerModel:
    """Paper eq. 32: specific force in the IMU frame, m/s^2."""

    sensor = "accelerometer"
    dim = 3
    nis_dof = 3

    def __init__(self, layout: StateLayout, spec: ImuSpec, gravity: float) -> None:
        self.layout = layout
        self.R_imu_b = spec.mounting.R_s_b.copy()
        self.t_b_imu = np.asarray(spec.mounting.t_b_s, dtype=float).copy()
        self.gravity = float(gravity)
        H = np.zeros((3, layout.n))
        H[:, layout.a] = self.R_imu_b
        if layout.alpha is not None:
            # alpha x t = -S(t) alpha
            H[:, layout.alpha] = -self.R_imu_b @ skew(self.t_b_imu)
        if layout.b_a is not None:
            H[:, layout.b_a] = np.eye(3)
        self._H = H
        self._slots = np.array(
            [
                layout.a.start,
                layout.q.start,
                layout.omega.start,
                -1 if layout.alpha is None else layout.alpha.start,
                -1 if layout.b_a is None else layout.b_a.start,
            ],
            dtype=np.int64,
        )

    def predict(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``h(x)`` (3,) and ``H`` (3, n).

        With ``z_b = R_bn e_3`` (the third row of ``R_nb``) the gravity term is
        ``-g z_b``; the centripetal term ``omega x (omega x r) = omega (omega.r) -
        r |omega|^2`` has ``d/domega = omega r^T + (omega.r) I - 2 r omega^T``.
        """
        return kernels.accelerometer_prediction(
            x, self._H, self.R_imu_b, self.t_b_imu, self.gravity, self._slots
        )


class GyroscopeModel:
    """Paper eq. 33: angular rate in the IMU frame, rad/s."""

    sensor = "gyroscope"
    dim = 3
    nis_dof = 3

    def __init__(self, layout: StateLayout, spec: ImuSpec) -> None:
        self.layout = layout
        self.R_imu_b = spec.mounting.R_s_b.copy()
        H = np.zeros((3, layout.n))
        H[:, layout.omega] = self.R_imu_b
        if layout.b_g is not None:
            H[:, layout.b_g] = np.eye(3)
        self._H = H

    def predict(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``h(x)`` (3,) and ``H`` (3, n) (constant: the model is linear)."""
        return np.dot(self._H, x), self._H


class MagnetometerModel:
    """Paper eq. 34 with the normalised local field: a unit vector in the magnetometer frame."""

    sensor = "mag"
    dim = 3
    nis_dof = 2  # the normalised vector varies in two directions only

    def __init__(self, layout: StateLayout, spec: MagSpec) -> None:
        self.layout = layout
        self.R_mag_b = spec.mounting.R_s_b.copy()
        field_n = np.asarray(spec.field_n, dtype=float)
        self.field_norm = float(np.linalg.norm(field_n))
        self.m_hat_n = field_n / self.field_norm
        self._soft_iron_inv = np.linalg.inv(np.asarray(spec.soft_iron, dtype=float))
        self._hard_iron = np.asarray(spec.hard_iron, dtype=float)

    def prepare(self, m_mag: FloatArray) -> FloatArray:
        """Calibrate (``A^-1 (m - b_hard)``) and normalise measured fields (N, 3), tesla."""
        m_cal = (np.asarray(m_mag, dtype=float) - self._hard_iron) @ self._soft_iron_inv.T
        unit: FloatArray = m_cal / np.linalg.norm(m_cal, axis=1, keepdims=True)
        return unit

    def predict(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``h(x)`` (3,) and ``H`` (3, n)."""
        return kernels.magnetometer_prediction(x, self.R_mag_b, self.m_hat_n, self.layout.q.start)


class DvlModel:
    """Paper eq. 35: velocity over ground of the DVL in the DVL frame, m/s."""

    sensor = "dvl"
    dim = 3
    nis_dof = 3

    def __init__(self, layout: StateLayout, spec: DvlSpec) -> None:
        self.layout = layout
        self.R_dvl_b = spec.mounting.R_s_b.copy()
        self.t_b_dvl = np.asarray(spec.mounting.t_b_s, dtype=float).copy()
        H = np.zeros((3, layout.n))
        H[:, layout.v] = self.R_dvl_b
        # omega x t = -S(t) omega
        H[:, layout.omega] = -self.R_dvl_b @ skew(self.t_b_dvl)
        self._H = H

    def predict(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``h(x)`` (3,) and ``H`` (3, n) (constant: the model is linear in v_b, omega_b)."""
        return np.dot(self._H, x), self._H


class DepthModel:
    """Depth of the pressure sensor below the surface, m, positive down."""

    sensor = "depth"
    dim = 1
    nis_dof = 1

    def __init__(self, layout: StateLayout, spec: DepthSpec) -> None:
        self.layout = layout
        self.t_b_depth = np.asarray(spec.mounting.t_b_s, dtype=float).copy()

    def predict(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``h(x)`` (1,) and ``H`` (1, n): ``p_z + R[2] . t`` and its derivative."""
        return kernels.depth_prediction(x, self.t_b_depth, self.layout.p.start, self.layout.q.start)
