"""Measurement models ``y = h(x) + e`` of paper section V, with analytic Jacobians.

Each model is built once for a :class:`~smoother.ekf.layout.StateLayout` and a
sensor mounting (``R_s_b`` body to sensor, lever arm ``t_b_s`` in metres) and
evaluates ``h(x)`` and ``H = dh/dx`` (paper eq. 39) for either EKF. Rotations
use the polynomial ``R(q)`` of :mod:`smoother.ekf.attitude`.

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
from smoother.ekf.attitude import d_rotate_entries, rotate_entries, skew3
from smoother.ekf.layout import StateLayout

FloatArray = NDArray[np.float64]


class AccelerometerModel:
    """Paper eq. 32: specific force in the IMU frame, m/s^2."""

    sensor = "accelerometer"
    dim = 3

    def __init__(self, layout: StateLayout, spec: ImuSpec, gravity: float) -> None:
        self.layout = layout
        self.R_imu_b = spec.mounting.R_s_b.copy()
        self.t_b_imu = np.asarray(spec.mounting.t_b_s, dtype=float).copy()
        self._t = tuple(self.t_b_imu.tolist())
        self.gravity = float(gravity)
        self._aligned = bool(np.array_equal(self.R_imu_b, np.eye(3)))  # R_imu_b = I: skip it
        H = np.zeros((3, layout.n))
        H[:, layout.a] = self.R_imu_b
        if layout.alpha is not None:
            # alpha x t = -S(t) alpha
            H[:, layout.alpha] = -self.R_imu_b @ skew3(self.t_b_imu)
        if layout.b_a is not None:
            H[:, layout.b_a] = np.eye(3)
        self._H = H
        self._H_alpha = None if layout.alpha is None else H[:, layout.alpha].copy()
        # the kinematic order has omega_b right after q_nb_wxyz: one write for both blocks
        q, omega = layout.q, layout.omega
        self._q_omega = slice(q.start, omega.stop) if q.stop == omega.start else None

    def predict(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``h(x)`` (3,) and ``H`` (3, n).

        With ``z_b = R_bn e_3`` (the third row of ``R_nb``) the gravity term is
        ``-g z_b``; the centripetal term ``omega x (omega x r) = omega (omega.r) -
        r |omega|^2`` has ``d/domega = omega r^T + (omega.r) I - 2 r omega^T``.
        """
        lay = self.layout
        values = x.tolist()
        a0, a1, a2 = values[lay.a]
        w, qx, qy, qz = values[lay.q]
        o0, o1, o2 = values[lay.omega]
        r0, r1, r2 = self._t
        g2 = 2.0 * self.gravity
        o_r = o0 * r0 + o1 * r1 + o2 * r2
        o_o = o0 * o0 + o1 * o1 + o2 * o2
        z0, z1, z2 = (
            2.0 * (qx * qz - w * qy),
            2.0 * (qy * qz + w * qx),
            1.0 - 2.0 * (qx * qx + qy * qy),
        )
        g = self.gravity
        # columns: f_b | d f_b / dq (4) | d f_b / domega (3), all in body axes
        M = np.array(
            [
                a0 - g * z0 + o0 * o_r - r0 * o_o,
                g2 * qy,
                -g2 * qz,
                g2 * w,
                -g2 * qx,
                o0 * r0 + o_r - 2.0 * r0 * o0,
                o0 * r1 - 2.0 * r0 * o1,
                o0 * r2 - 2.0 * r0 * o2,
                a1 - g * z1 + o1 * o_r - r1 * o_o,
                -g2 * qx,
                -g2 * w,
                -g2 * qz,
                -g2 * qy,
                o1 * r0 - 2.0 * r1 * o0,
                o1 * r1 + o_r - 2.0 * r1 * o1,
                o1 * r2 - 2.0 * r1 * o2,
                a2 - g * z2 + o2 * o_r - r2 * o_o,
                0.0,
                2.0 * g2 * qx,
                2.0 * g2 * qy,
                0.0,
                o2 * r0 - 2.0 * r2 * o0,
                o2 * r1 - 2.0 * r2 * o1,
                o2 * r2 + o_r - 2.0 * r2 * o2,
            ]
        ).reshape(3, 8)
        out = M if self._aligned else self.R_imu_b @ M
        h = out[:, 0]
        if lay.alpha is not None and self._H_alpha is not None:
            h = h + np.dot(self._H_alpha, x[lay.alpha])
        if lay.b_a is not None:
            h = h + x[lay.b_a]
        H = self._H.copy()
        if self._q_omega is not None:
            H[:, self._q_omega] = out[:, 1:8]
        else:
            H[:, lay.q] = out[:, 1:5]
            H[:, lay.omega] = out[:, 5:8]
        return h, H


class GyroscopeModel:
    """Paper eq. 33: angular rate in the IMU frame, rad/s."""

    sensor = "gyroscope"
    dim = 3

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

    def __init__(self, layout: StateLayout, spec: MagSpec) -> None:
        self.layout = layout
        self.R_mag_b = spec.mounting.R_s_b.copy()
        self._aligned = bool(np.array_equal(self.R_mag_b, np.eye(3)))  # R_mag_b = I: skip it
        field_n = np.asarray(spec.field_n, dtype=float)
        self.field_norm = float(np.linalg.norm(field_n))
        self.m_hat_n = field_n / self.field_norm
        self._m_hat_n = tuple(self.m_hat_n.tolist())
        self._soft_iron_inv = np.linalg.inv(np.asarray(spec.soft_iron, dtype=float))
        self._hard_iron = np.asarray(spec.hard_iron, dtype=float)

    def prepare(self, m_mag: FloatArray) -> FloatArray:
        """Calibrate (``A^-1 (m - b_hard)``) and normalise measured fields (N, 3), tesla."""
        m_cal = (np.asarray(m_mag, dtype=float) - self._hard_iron) @ self._soft_iron_inv.T
        unit: FloatArray = m_cal / np.linalg.norm(m_cal, axis=1, keepdims=True)
        return unit

    def predict(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``h(x)`` (3,) and ``H`` (3, n)."""
        lay = self.layout
        q = x[lay.q].tolist()
        m = self._m_hat_n
        m_b = rotate_entries(q, m, -1.0)
        D = d_rotate_entries(q, m, -1.0)
        M = np.array(
            [
                *(m_b[0], D[0], D[1], D[2], D[3]),
                *(m_b[1], D[4], D[5], D[6], D[7]),
                *(m_b[2], D[8], D[9], D[10], D[11]),
            ]
        ).reshape(3, 5)
        out = M if self._aligned else self.R_mag_b @ M
        H = np.zeros((3, lay.n))
        H[:, lay.q] = out[:, 1:5]
        return out[:, 0], H


class DvlModel:
    """Paper eq. 35: velocity over ground of the DVL in the DVL frame, m/s."""

    sensor = "dvl"
    dim = 3

    def __init__(self, layout: StateLayout, spec: DvlSpec) -> None:
        self.layout = layout
        self.R_dvl_b = spec.mounting.R_s_b.copy()
        self.t_b_dvl = np.asarray(spec.mounting.t_b_s, dtype=float).copy()
        H = np.zeros((3, layout.n))
        H[:, layout.v] = self.R_dvl_b
        # omega x t = -S(t) omega
        H[:, layout.omega] = -self.R_dvl_b @ skew3(self.t_b_dvl)
        self._H = H

    def predict(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``h(x)`` (3,) and ``H`` (3, n) (constant: the model is linear in v_b, omega_b)."""
        return np.dot(self._H, x), self._H


class DepthModel:
    """Depth of the pressure sensor below the surface, m, positive down."""

    sensor = "depth"
    dim = 1

    def __init__(self, layout: StateLayout, spec: DepthSpec) -> None:
        self.layout = layout
        self.t_b_depth = np.asarray(spec.mounting.t_b_s, dtype=float).copy()
        self._t = tuple(self.t_b_depth.tolist())
        H = np.zeros((1, layout.n))
        H[0, layout.p.start + 2] = 1.0
        self._H = H

    def predict(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``h(x)`` (1,) and ``H`` (1, n): ``p_z + R[2] . t`` and its derivative."""
        lay = self.layout
        w, qx, qy, qz = x[lay.q].tolist()
        t0, t1, t2 = self._t
        # third row of R(q): [2(xz - wy), 2(yz + wx), 1 - 2(x^2 + y^2)]
        h = x[lay.p.start + 2] + (
            2.0 * (qx * qz - w * qy) * t0
            + 2.0 * (qy * qz + w * qx) * t1
            + (1.0 - 2.0 * (qx * qx + qy * qy)) * t2
        )
        H = self._H.copy()
        H[0, lay.q] = [
            2.0 * (-qy * t0 + qx * t1),
            2.0 * (qz * t0 + w * t1 - 2.0 * qx * t2),
            2.0 * (-w * t0 + qz * t1 - 2.0 * qy * t2),
            2.0 * (qx * t0 + qy * t1),
        ]
        return np.array([h]), H
