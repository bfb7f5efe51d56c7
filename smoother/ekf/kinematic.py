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

from smoother.ekf import kernels
from smoother.ekf.layout import StateLayout, kinematic_layout
from smoother.ekf.memo import NoiseCache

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
    """Eq. 29 with its analytic Jacobian (eq. 38), compiled (:func:`kernels.kinematic_step`)."""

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
        return kernels.kinematic_step(x, dt)

    def noise(self, dt: float) -> FloatArray:
        """``Q_D = T Q`` (paper section IV.B), read-only (kept for the recurring ``T``)."""
        return self._noise(dt)
