"""The hydrodynamic process model of paper section IV (eqs. 8, 19-25).

State ``x = [eta, nu, a_b, alpha_b] = [p_n, q_nb_wxyz, v_b, omega_b, a_b, alpha_b]``
(+ ``b_g_imu, b_a_imu`` in extended mode); input ``u = tau`` (6,), the generalised thrust of
the thruster inputs (eqs. 19-23, computed once per input sample by
:func:`thrust_from_inputs`) held constant over each interval. Euler
discretisation over ``T`` seconds (eq. 24):

    p_n' = p_n + T R_nb v_b                                  (24a)
    q'   = q + T/2 S(omega_b) q                              (24a, eq. 28)
    nu'  = nu + T (nu_dot(nu, q, tau) + eps)                 (24b)
    a_b' = nu_dot_lin(nu, q, tau) + omega_b x v_b + eps_lin
    alpha_b' = nu_dot_ang(nu, q, tau) + eps_ang

with ``nu_dot = M^-1 (tau - C(nu) nu - D(nu) nu - g(q))`` (eq. 8b) from
:class:`smoother.vehicle.HydrodynamicModel`. The water is assumed still
(``nu_r = nu``): the EKF has no current state, as in the paper.

How ``a_b`` and ``alpha_b`` are propagated: the accelerometer model (eq. 32)
needs the inertial acceleration of the body origin in the body frame,
``a_b = v_b_dot + omega_b x v_b``, and, since the IMU is off the body origin,
the angular acceleration ``alpha_b = omega_b_dot``. The hydrodynamic EKF takes
both from the model: they are the accelerations the model applied over the step
just taken, plus the same unmodelled acceleration ``eps`` that drove ``nu``.
``eps`` (6: m/s^2, rad/s^2) is white with continuous densities ``q_lin``,
``q_ang`` per axis; over a step its mean has covariance ``Q_c / T``, so (paper:
``Q_D = T Q``), with ``acc = [a_b, alpha_b]``,

    Cov(nu') += T Q_c,    Cov(acc') += Q_c / T,    Cov(nu', acc') += Q_c.

The accelerometer therefore measures the model error of the last step, and its
update moves ``nu`` by the same amount through this correlation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smoother.ekf import kernels
from smoother.ekf.layout import StateLayout, hydrodynamic_layout
from smoother.ekf.memo import NoiseCache
from smoother.vehicle import HydrodynamicModel

FloatArray = NDArray[np.float64]


#: The block order :func:`smoother.ekf.kernels.hydrodynamic_step` relies on.
HYDRODYNAMIC_ORDER = ("p_n", "q_nb_wxyz", "v_b", "omega_b", "a_b", "alpha_b")


@dataclass(frozen=True)
class HydrodynamicNoise:
    """Densities of the unmodelled acceleration and of the IMU bias random walks.

    ``linear_density`` (m/s^2/sqrt(Hz), surge, sway, heave) and
    ``angular_density`` (rad/s^2/sqrt(Hz), roll, pitch, yaw) per body axis; bias
    random walks in rad/s^2/sqrt(Hz) and m/s^3/sqrt(Hz) (extended mode only).
    """

    linear_density: tuple[float, float, float]
    angular_density: tuple[float, float, float]
    gyro_bias_random_walk: float = 0.0
    accel_bias_random_walk: float = 0.0


def thrust_from_inputs(model: HydrodynamicModel, u: FloatArray) -> FloatArray:
    """``tau`` (N, 6) of thruster inputs (N, n): clip, eq. 20 curves, eqs. 21-23 allocation."""
    return model.thrusters.tau(model.thrusters.static_forces(np.asarray(u, dtype=float)))


class HydrodynamicProcess:
    """Eq. 24 with the ``a_b``, ``alpha_b`` propagation above and its analytic Jacobian."""

    def __init__(
        self, model: HydrodynamicModel, noise: HydrodynamicNoise, *, extended: bool
    ) -> None:
        self.model = model
        self._layout = hydrodynamic_layout(extended=extended)
        lay = self._layout
        nu = slice(lay.v.start, lay.omega.stop)
        if lay.blocks[:6] != HYDRODYNAMIC_ORDER or lay.alpha is None:
            raise ValueError(f"the hydrodynamic process needs the state order {HYDRODYNAMIC_ORDER}")
        acc = slice(lay.a.start, lay.alpha.stop)
        Q_c = np.diag(np.square(np.r_[noise.linear_density, noise.angular_density]))
        # Q_D = dt * A + B + C / dt
        self._Q_dt = np.zeros((lay.n, lay.n))
        self._Q_dt[nu, nu] = Q_c
        if lay.b_g is not None and lay.b_a is not None:
            self._Q_dt[lay.b_g, lay.b_g] = noise.gyro_bias_random_walk**2 * np.eye(3)
            self._Q_dt[lay.b_a, lay.b_a] = noise.accel_bias_random_walk**2 * np.eye(3)
        self._Q_const = np.zeros((lay.n, lay.n))
        self._Q_const[nu, acc] = Q_c
        self._Q_const[acc, nu] = Q_c
        self._Q_inv_dt = np.zeros((lay.n, lay.n))
        self._Q_inv_dt[acc, acc] = Q_c
        self._noise = NoiseCache(lambda dt: dt * self._Q_dt + self._Q_const + self._Q_inv_dt / dt)
        self._zero_tau = np.zeros(6)
        self._nu = nu
        self.noise_model = noise

    @property
    def layout(self) -> StateLayout:
        """The hydrodynamic state layout."""
        return self._layout

    def step(
        self, x: FloatArray, tau_b: FloatArray | None, dt: float
    ) -> tuple[FloatArray, FloatArray]:
        """Eq. 24 with ``tau_b`` held (zero thrust when ``None``) and its Jacobian.

        ``F`` blocks: ``dp/dq = T d(R v)/dq``, ``dp/dv = T R``, ``dq/dq = I + T/2 S(omega)``,
        ``dq/domega = T/2 W(q)``, ``dnu/d(q, nu) = [0, I] + T d nu_dot/d(q, nu)``,
        ``d acc/d(q, nu) = d nu_dot/d(q, nu)`` plus ``d(omega x v)/d(v, omega) =
        [S(omega), -S(v)]`` in the ``a_b`` rows; ``d acc/d acc = 0``.
        """
        tau = self._zero_tau if tau_b is None else tau_b
        nu_dot, D_nudot_nu, D_nudot_q = self.model.nu_dot_and_jacobians(
            x[self._nu], x[self._layout.q], tau
        )
        return kernels.hydrodynamic_step(x, dt, nu_dot, D_nudot_nu, D_nudot_q)

    def noise(self, dt: float) -> FloatArray:
        """``Q_D`` over ``dt`` (see the module docstring), read-only (kept for the recurring
        ``dt``)."""
        return self._noise(dt)
