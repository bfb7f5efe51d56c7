"""The kinematic process model of paper section IV.C (eqs. 26-30).

State (eq. 26) ``x = [p_n, v_b, a_b, q_nb_wxyz, omega_b]`` (+ ``b_g_imu, b_a_imu`` in
extended mode); the IMU enters through the measurement models (eqs. 32-33),
not as an input. Euler discretisation over ``T`` seconds (eq. 29):

    p_n'   = p_n + T R_nb v_b                    (29a)
    v_b'   = v_b + T (a_b - omega_b x v_b)         (29b)
    a_b'   = a_b - T (omega_b x a_b) + T w_a       (29c)
    q'     = q + T/2 S(omega_b) q                  (29d)
    omega' = omega_b + T w_omega                   (29e)
    b'     = b + w_b                               (extended: random walks)

``w_a`` is the unknown jerk and ``w_omega`` the unknown angular acceleration,
white with continuous spectral densities ``q_jerk`` ((m/s^3)^2/Hz) and
``q_alpha`` ((rad/s^2)^2/Hz); the discrete covariance is ``Q_D = T Q`` (paper
section IV.B), i.e. ``Var(T w_a) = T q_jerk``. The bias random walks use the
IMU's densities (``T sigma_rw^2``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smoother.ekf.attitude import d_rotate_entries, rotation_entries
from smoother.ekf.layout import StateLayout, kinematic_layout
from smoother.ekf.memo import NoiseCache
from smoother.ekf.scatter import BlockScatter

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class KinematicNoise:
    """Continuous process-noise densities of eq. 29 (see the module docstring).

    ``jerk_density``: m/s^3/sqrt(Hz); ``angular_acceleration_density``:
    rad/s^2/sqrt(Hz); bias random walks: rad/s^2/sqrt(Hz) and m/s^3/sqrt(Hz)
    (used in extended mode only).
    """

    jerk_density: float
    angular_acceleration_density: float
    gyro_bias_random_walk: float = 0.0
    accel_bias_random_walk: float = 0.0


class KinematicModel:
    """Eq. 29 with its analytic Jacobian (eq. 38), in scalar arithmetic for speed."""

    def __init__(self, noise: KinematicNoise, *, extended: bool) -> None:
        self._layout = kinematic_layout(extended=extended)
        lay = self._layout
        density = np.zeros(lay.n)
        density[lay.a] = noise.jerk_density**2
        density[lay.omega] = noise.angular_acceleration_density**2
        if lay.b_g is not None and lay.b_a is not None:
            density[lay.b_g] = noise.gyro_bias_random_walk**2
            density[lay.b_a] = noise.accel_bias_random_walk**2
        self._Q_per_s = np.diag(density)
        self._noise = NoiseCache(lambda dt: dt * self._Q_per_s)
        self._F = BlockScatter(
            np.eye(lay.n),
            [
                (lay.p, lay.v),
                (lay.p, lay.q),
                (lay.v, lay.v),
                (lay.v, lay.a),
                (lay.v, lay.omega),
                (lay.a, lay.a),
                (lay.a, lay.omega),
                (lay.q, lay.q),
                (lay.q, lay.omega),
            ],
        )
        self._kinematic = slice(0, lay.omega.stop)
        self.noise_model = noise

    @property
    def layout(self) -> StateLayout:
        """The kinematic state layout."""
        return self._layout

    def step(
        self, x: FloatArray, tau_b: FloatArray | None, dt: float
    ) -> tuple[FloatArray, FloatArray]:
        """Eq. 29 (``tau_b`` is unused: the kinematic model has no input) and its Jacobian.

        ``F`` blocks: ``dp/dv = T R``, ``dp/dq = T d(R v)/dq``, ``dv/dv = I - T S(omega)``,
        ``dv/da = T I``, ``dv/domega = T S(v)``, ``da/da = I - T S(omega)``,
        ``da/domega = T S(a)``, ``dq/dq = I + T/2 S(omega)`` (eq. 28),
        ``dq/domega = T/2 W(q)``; the rest is the identity.
        """
        px, py, pz, vx, vy, vz, ax, ay, az, qw, qx, qy, qz, wx, wy, wz = x[self._kinematic].tolist()
        R = rotation_entries(qw, qx, qy, qz)
        h = 0.5 * dt
        x_next = x.copy()
        x_next[self._kinematic] = [
            px + dt * (R[0] * vx + R[1] * vy + R[2] * vz),
            py + dt * (R[3] * vx + R[4] * vy + R[5] * vz),
            pz + dt * (R[6] * vx + R[7] * vy + R[8] * vz),
            vx + dt * (ax - (wy * vz - wz * vy)),
            vy + dt * (ay - (wz * vx - wx * vz)),
            vz + dt * (az - (wx * vy - wy * vx)),
            ax - dt * (wy * az - wz * ay),
            ay - dt * (wz * ax - wx * az),
            az - dt * (wx * ay - wy * ax),
            qw + h * (-qx * wx - qy * wy - qz * wz),
            qx + h * (qw * wx - qz * wy + qy * wz),
            qy + h * (qz * wx + qw * wy - qx * wz),
            qz + h * (-qy * wx + qx * wy + qw * wz),
            wx,
            wy,
            wz,
        ]
        tx, ty, tz = dt * wx, dt * wy, dt * wz
        i_minus_t_s_omega = [1.0, tz, -ty, -tz, 1.0, tx, ty, -tx, 1.0]
        hx, hy, hz = h * wx, h * wy, h * wz
        F = self._F.fill(
            [dt * r for r in R]
            + [dt * d for d in d_rotate_entries((qw, qx, qy, qz), (vx, vy, vz), 1.0)]
            + i_minus_t_s_omega
            + [dt, 0.0, 0.0, 0.0, dt, 0.0, 0.0, 0.0, dt]
            + [0.0, -dt * vz, dt * vy, dt * vz, 0.0, -dt * vx, -dt * vy, dt * vx, 0.0]
            + i_minus_t_s_omega
            + [0.0, -dt * az, dt * ay, dt * az, 0.0, -dt * ax, -dt * ay, dt * ax, 0.0]
            + [1.0, -hx, -hy, -hz, hx, 1.0, hz, -hy, hy, -hz, 1.0, hx, hz, hy, -hx, 1.0]
            + [-h * qx, -h * qy, -h * qz, h * qw, -h * qz, h * qy]
            + [h * qz, h * qw, -h * qx, -h * qy, h * qx, h * qw]
        )
        return x_next, F

    def noise(self, dt: float) -> FloatArray:
        """``Q_D = T Q`` (paper section IV.B), read-only (kept for the recurring ``T``)."""
        return self._noise(dt)
