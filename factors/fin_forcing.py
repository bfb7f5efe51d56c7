"""Control-surface forces on one body axis, as forcing profiles of the speed factor.

A fin ``i`` at ``r_i`` (body FRD, m) with lift direction ``n_i`` (unit, perpendicular to
``e_x``), lift coefficient ``c_L,i`` (N s^2/m^2 per rad) and drag coefficient
``c_D,i`` (N s^2/m^2 per rad^2) deflected by ``delta_i`` (rad) pushes with (Fossen,
*Handbook of Marine Craft Hydrodynamics*, 2nd ed., ch. 9; Prestero's REMUS model)

    L_i = c_L,i (u |u| delta_i - |u| n_i . (v_r + omega_b x r_i))
    D_i = c_D,i u |u| delta_i^2
    F_i = L_i n_i - D_i e_x,   tau_i = [F_i; r_i x F_i]

with ``u = e_x . v_r`` the surge speed through the water (the rotation's share of the
fin's own forward speed, ``(omega x r_i)_x``, is left out: a few mm/s at the tail of a
turning vehicle). Along body axis ``a`` the fins' force is ``sum_p s_p P_p`` with the
through-water velocity ``nu = nu_r_i`` of keyframe i held over the interval (as the
Coriolis coupling of :mod:`factors.hydrodynamic_speed` holds the other speeds), five
profiles per segment ``k`` (N per unit scale) and their scales:

    P_0 = sum_i (l_ai c_L,i delta_ik + d_ai c_D,i delta_ik^2)     s_0 = u |u|
    P_1+j = sum_i l_ai c_L,i n_i[j]        (j = 0, 1, 2)            s_1+j = -|u| nu[j]
    P_4 = sum_i l_ai c_L,i n_i . (omega_k x r_i)                    s_4 = -|u|

``l_ai`` is row ``a`` of the fin's lift column ``[n_i; r_i x n_i]`` and ``d_ai`` of its
drag column ``-[e_x; r_i x e_x]``. :meth:`FinForcing.scales` returns the scales and
their derivatives with respect to ``nu`` (5, 3), which the factor chains with the
integrator's forcing sensitivities into its Jacobians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from factors._linalg import FloatArray

_E_X = np.array([1.0, 0.0, 0.0])


@dataclass(frozen=True)
class FinForcing:
    """The fins' force profiles along one axis, (N segments, 5) N per unit scale."""

    profiles: FloatArray

    def __post_init__(self) -> None:
        profiles = np.asarray(self.profiles, dtype=np.float64)
        if profiles.ndim != 2 or profiles.shape[1] != 5 or not np.all(np.isfinite(profiles)):
            raise ValueError(f"fin profiles must be a finite (N, 5) array, got {profiles.shape}")
        object.__setattr__(self, "profiles", profiles)

    @staticmethod
    def scales(nu: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``s`` (5,) and ``d s / d nu`` (5, 3) at the through-water velocity ``nu`` (m/s)."""
        u = float(nu[0])
        speed, sign = abs(u), float(np.sign(u))
        s = np.array([u * speed, -speed * nu[0], -speed * nu[1], -speed * nu[2], -speed])
        ds = np.zeros((5, 3))
        ds[0, 0] = 2.0 * speed
        for j in range(3):
            ds[1 + j, 0] = -sign * nu[j]
            ds[1 + j, j] += -speed
        ds[4, 0] = -sign
        return s, ds


def fin_forcing(
    axis: int,
    *,
    positions_b: FloatArray,
    lift_directions_b: FloatArray,
    lift_coefficients: FloatArray,
    drag_coefficients: FloatArray,
    deflections: FloatArray,
    omega_b: FloatArray,
) -> FinForcing:
    """The profiles of :class:`FinForcing` along body ``axis`` (0, 1, 2) for ``n`` fins.

    ``positions_b``, ``lift_directions_b`` (n, 3); coefficients (n,); ``deflections``
    (N, n) rad and ``omega_b`` (N, 3) rad/s held over each of the N segments.
    """
    r = np.asarray(positions_b, dtype=np.float64).reshape(-1, 3)
    n = np.asarray(lift_directions_b, dtype=np.float64).reshape(-1, 3)
    c_l = np.asarray(lift_coefficients, dtype=np.float64)
    c_d = np.asarray(drag_coefficients, dtype=np.float64)
    delta = np.asarray(deflections, dtype=np.float64)
    omega = np.asarray(omega_b, dtype=np.float64)
    lift_row = np.hstack([n, np.cross(r, n)])[:, axis] * c_l  # (n,) l_ai c_L,i
    drag_row = -np.hstack([np.tile(_E_X, (r.shape[0], 1)), np.cross(r, _E_X)])[:, axis] * c_d
    turning = np.einsum("kfj,fj->kf", np.cross(omega[:, None, :], r[None, :, :]), n)
    profiles = np.column_stack(
        [
            delta @ lift_row + (delta * delta) @ drag_row,
            np.tile(lift_row @ n, (delta.shape[0], 1)),
            turning @ lift_row,
        ]
    )
    return FinForcing(profiles)
