"""Control-surface forces of a fin-steered vehicle (a torpedo AUV's rudders and planes).

The standard torpedo-AUV form (Fossen, *Handbook of Marine Craft Hydrodynamics and
Motion Control*, 2nd ed. 2021, ch. 9, lift and drag of a control surface; Prestero,
*Verification of a six-degree of freedom simulation model for the REMUS AUV*, MIT
2001, sec. 3.7, fin lift ``Y_uudr u^2 delta_r`` with the fins' share of ``Y_uv``,
``Y_ur``): lift and drag proportional to the square of the through-water speed and
to the fin's angle of attack. For fin ``i`` at ``r_i`` (body FRD, m) with stock axis
``a_i`` (unit, perpendicular to ``e_x``) and deflection ``delta_i`` (rad):

    w_i = v_r + omega_b x r_i                   (through-water velocity of the fin)
    u_f = e_x . w_i,   w_n = n_i . w_i,   n_i = a_i x e_x   (lift direction)
    L_i = c_L (u_f |u_f| delta_i - |u_f| w_n)    (= c_L u_f^2 (delta - w_n / u_f), forward)
    D_i = c_D u_f |u_f| delta_i^2
    F_i = L_i n_i - D_i e_x,    tau_i = [F_i; r_i x F_i]

The ``- |u_f| w_n`` term is the lift of the flow angle at the fin (sideslip and the
turn rate seen at the tail): what makes the tail stabilise the hull. ``c_L = rho A
C_L_alpha / 2`` (N s^2/m^2 per rad), ``c_D`` (N s^2/m^2 per rad^2). The water is the
frame of ``v_r``: ``nu_r = nu - [R_bn c_n; 0]``.

:meth:`FinBank.tau` gives ``sum_i tau_i`` for one or many states;
:meth:`FinBank.tau_and_jacobian` also ``d tau / d nu_r`` (6, 6), the term the
hydrodynamic EKF adds to its model Jacobian. Deflections are clipped to each fin's
range.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import Fin
from smoother.rotations import skew

FloatArray = NDArray[np.float64]

_E_X = np.array([1.0, 0.0, 0.0])


class FinBank:
    """The fins of one vehicle (:mod:`smoother.fins` has the model)."""

    def __init__(self, fins: Sequence[Fin]) -> None:
        self.fins = tuple(fins)
        self.n = len(self.fins)
        self.names = tuple(f.name for f in self.fins)
        self.positions = np.array([f.position_b for f in self.fins], dtype=float).reshape(-1, 3)
        axes = np.array([f.axis_b for f in self.fins], dtype=float).reshape(-1, 3)
        self.lift_directions = np.cross(axes, _E_X)
        self.lift = np.array([f.lift_coefficient for f in self.fins], dtype=float)
        self.drag = np.array([f.drag_coefficient for f in self.fins], dtype=float)
        self.angle_min = np.array([f.angle_min for f in self.fins], dtype=float)
        self.angle_max = np.array([f.angle_max for f in self.fins], dtype=float)
        # tau = W @ [L; D] per fin: columns [n_i; r_i x n_i] and [-e_x; -(r_i x e_x)]
        self._lift_columns = np.vstack(
            [self.lift_directions.T, np.cross(self.positions, self.lift_directions).T]
        )
        self._drag_columns = -np.vstack(
            [np.tile(_E_X, (self.n, 1)).T, np.cross(self.positions, _E_X).T]
        )

    def clipped(self, angles: FloatArray) -> FloatArray:
        """Deflections (rad) clipped to each fin's range, (n,) or (N, n)."""
        clipped: FloatArray = np.clip(
            np.asarray(angles, dtype=float), self.angle_min, self.angle_max
        )
        return clipped

    def _flow(self, nu_r: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``u_f`` and ``w_n`` per fin, (N, n), for (N, 6) relative velocities."""
        v, omega = nu_r[:, :3], nu_r[:, 3:]
        # w_i = v + omega x r_i, per state and fin
        w = v[:, None, :] + np.cross(omega[:, None, :], self.positions[None, :, :])
        return w[..., 0], np.einsum("nfk,fk->nf", w, self.lift_directions)

    def tau(self, nu_r: FloatArray, angles: FloatArray) -> FloatArray:
        """Generalised fin force ``[X, Y, Z, K, M, N]`` (N, N m): (6,) for one state,
        (N, 6) for (N, 6) states and (N, n) deflections (rad)."""
        single = np.ndim(nu_r) == 1
        nu = np.atleast_2d(np.asarray(nu_r, dtype=float))
        delta = np.atleast_2d(self.clipped(angles))
        u_f, w_n = self._flow(nu)
        lift = self.lift * (u_f * np.abs(u_f) * delta - np.abs(u_f) * w_n)
        drag = self.drag * u_f * np.abs(u_f) * delta * delta
        result: FloatArray = lift @ self._lift_columns.T + drag @ self._drag_columns.T
        return result[0] if single else result

    def tau_and_jacobian(
        self, nu_r: FloatArray, angles: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """``tau`` (6,) and ``d tau / d nu_r`` (6, 6) at one state (module docstring)."""
        nu = np.asarray(nu_r, dtype=float)
        delta = self.clipped(angles)
        tau = self.tau(nu, delta)
        jacobian = np.zeros((6, 6))
        for i in range(self.n):
            r, n_i = self.positions[i], self.lift_directions[i]
            d_w = np.hstack([np.eye(3), -skew(r)])  # d w_i / d nu_r
            w = nu[:3] + np.cross(nu[3:], r)
            u_f, w_n = float(w[0]), float(n_i @ w)
            d_u = d_w[0]
            d_wn = n_i @ d_w
            sign = float(np.sign(u_f))
            d_lift = self.lift[i] * (
                2.0 * abs(u_f) * delta[i] * d_u - sign * w_n * d_u - abs(u_f) * d_wn
            )
            d_drag = self.drag[i] * 2.0 * abs(u_f) * delta[i] ** 2 * d_u
            jacobian += np.outer(self._lift_columns[:, i], d_lift)
            jacobian += np.outer(self._drag_columns[:, i], d_drag)
        return tau, jacobian

    def lift_per_rad(self, speed: float) -> FloatArray:
        """``d tau / d delta`` (6, n) at forward speed ``speed`` (m/s) straight ahead: each
        fin's control effect (for an autopilot's allocation)."""
        return self._lift_columns * (self.lift * speed * abs(speed))
