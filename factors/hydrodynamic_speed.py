"""Hydrodynamic speed prediction factor: thruster-driven through-water speed (paper eq. 8).

Through-water speed along body axis ``a`` (0 surge ``u_r``, 1 sway ``v_r``,
2 heave ``w_r``; :class:`~factors.axis_parameters.Axis`), m/s::

    nu_r = R_nb^T (v_n - c_n),    u_a = e_a^T nu_r

predicted from keyframe i to keyframe j by integrating one decoupled axis of
``M nu_dot + C(nu) nu + D(nu) nu = tau`` (paper eqs. 10, 11, 16;
:mod:`factors.axis_parameters`, :mod:`factors.axis_integration`), for surge::

    m_x u_dot = k_t X_thrust - k_d (X_u u + X_uu |u| u) + F_coupling

``X_thrust`` (N) is the thruster force along the axis held over each segment
(computed by the caller from the thruster inputs), ``k_d``, ``k_t``
dimensionless drag and thrust scales (nominal 1; optionally estimated as the
``Vector2`` variable ``[k_d, k_t]``).

``F_coupling`` is off unless :class:`CoriolisCoupling` is given. It is then the
rigid-body plus added-mass Coriolis/centripetal force of a diagonal inertia
matrix ``diag(m_x, m_y, m_z)``, ``-(omega_b x (M nu_r))_a``; for surge
``m_y v_r r - m_z w_r q``; for sway ``m_z w_r p - m_x u_r r``; for heave
``m_x u_r q - m_y v_r p``; in general, with ``(b, c) = (a + 1, a + 2) mod 3``,
``m_b nu_r[b] omega[c] - m_c nu_r[c] omega[b]``: two force profiles
``m_b omega[c]`` and ``-m_c omega[b]`` (N per m/s) scaled by ``nu_r_i[b]`` and
``nu_r_i[c]``. The body rates ``omega_b = (p, q, r)`` are the measured rates
held over each segment; the other two through-water speeds are those of
keyframe i held over the interval. Off-diagonal added mass (coupling through
``M``) is not modelled.

Error (m/s)::

    e = u_a(X_j, V_j, C_i) - u_pred(nu_r_i, k_d, k_t)

with keys ``X_i, V_i, X_j, V_j, C_i`` (the current of keyframe i is held over
the interval) and optionally the scales key. Jacobians (retraction
``R_nb Exp(dtheta)``, ``p_n + R_nb dp``; ``nu_i = nu_r_i``, ``nu_j = nu_r_j``)::

    g^T = d u_pred / d nu_i = (d u_pred / d u_0) e_a^T
                              [+ (d u_pred / d s_b) e_b^T + (d u_pred / d s_c) e_c^T]
    D_e_dtheta_i = -g^T [nu_i]x     D_e_dp_i = 0     D_e_dv_i = -g^T R_i^T
    D_e_dtheta_j = e_a^T [nu_j]x    D_e_dp_j = 0     D_e_dv_j = e_a^T R_j^T
    D_e_dc_i     = g^T R_i^T - e_a^T R_j^T
    D_e_d[k_d, k_t] = -[d u_pred / d k_d, d u_pred / d k_t]

(the bracketed coupling terms only with :class:`CoriolisCoupling`; ``s_b``,
``s_c`` are the forcing scales ``nu_i[b]``, ``nu_i[c]``). Control surfaces
(:class:`factors.fin_forcing.FinForcing`, optional) add their force profiles with
scales that are functions of ``nu_i``; ``g`` then also gets
``sum_p (d u_pred / d s_p) d s_p / d nu_i``. Units: m/s per rad
for the rotations, dimensionless for the velocities and the current, m/s per
unit scale. The derivatives of ``u_pred`` are the integrator's forward
sensitivities, exact for the computed prediction.

A CustomFactor: no built-in GTSAM factor integrates a nonlinear drag ODE
between two states.
"""

from __future__ import annotations

from dataclasses import dataclass

import gtsam
import numpy as np

from factors._linalg import FloatArray, as_vector, positive, skew
from factors.axis_integration import MAX_STEP_S, ThrustSegments, integrate_axis_speed
from factors.axis_parameters import Axis, AxisParameters
from factors.fin_forcing import FinForcing
from factors.keys import KeyframeKeys
from factors.noise import RobustSpec, diagonal_noise


@dataclass(frozen=True)
class CoriolisCoupling:
    """Inputs of the Coriolis/centripetal coupling term (see the module docstring).

    ``masses_b``: diagonal inertia ``(m_x, m_y, m_z)`` including added mass, kg;
    ``omega_b``: (N, 3) measured body rates ``(p, q, r)``, rad/s, one row per
    thrust segment.
    """

    masses_b: FloatArray
    omega_b: FloatArray

    def __post_init__(self) -> None:
        masses = as_vector(self.masses_b, 3, "masses_b")
        if not np.all(masses > 0.0):
            raise ValueError(f"masses_b must be positive, got {masses}")
        rates = np.asarray(self.omega_b, dtype=np.float64)
        if rates.ndim != 2 or rates.shape[1] != 3 or not np.all(np.isfinite(rates)):
            raise ValueError(f"omega_b must be a finite (N, 3) array, got shape {rates.shape}")
        object.__setattr__(self, "masses_b", masses)
        object.__setattr__(self, "omega_b", rates)


def _forcing_profiles(
    axis: Axis, segments: ThrustSegments, coriolis: CoriolisCoupling | None
) -> FloatArray:
    """Columns: thrust, then (with coupling) the forces per m/s of ``nu_r[b]`` and ``nu_r[c]``."""
    if coriolis is None:
        return segments.force_n.reshape(-1, 1)
    if coriolis.omega_b.shape[0] != segments.force_n.shape[0]:
        raise ValueError(
            f"CoriolisCoupling has {coriolis.omega_b.shape[0]} rate rows for "
            f"{segments.force_n.shape[0]} thrust segments"
        )
    b, c = (axis + 1) % 3, (axis + 2) % 3
    masses, rates = coriolis.masses_b, coriolis.omega_b
    return np.column_stack([segments.force_n, masses[b] * rates[:, c], -masses[c] * rates[:, b]])


def hydrodynamic_speed_factor(
    keys_i: KeyframeKeys,
    keys_j: KeyframeKeys,
    segments: ThrustSegments,
    params: AxisParameters,
    *,
    sigma: float,
    axis: Axis = Axis.SURGE,
    scales_key: int | None = None,
    drag_scale: float = 1.0,
    thrust_scale: float = 1.0,
    coriolis: CoriolisCoupling | None = None,
    robust: RobustSpec | None = None,
    max_step_s: float = MAX_STEP_S,
    fins: FinForcing | None = None,
) -> gtsam.CustomFactor:
    """Through-water speed prediction along ``axis`` from keyframe i to j.

    Keys ``keys_i.pose, keys_i.velocity, keys_j.pose, keys_j.velocity,
    keys_i.current`` and, if given, ``scales_key`` (``Vector2 [drag_scale,
    thrust_scale]``; otherwise the fixed ``drag_scale``, ``thrust_scale`` are
    used). ``params``: mass and drag of ``axis``; ``sigma`` (m/s) is the
    prediction error over this interval; ``max_step_s``: longest RK4 step (s);
    ``fins``: the control surfaces' force profiles along ``axis`` (none: no fins).
    """
    noise = diagonal_noise(np.array([positive(sigma, "speed prediction sigma")]), robust)
    step = positive(max_step_s, "max_step_s")
    forcing = _forcing_profiles(axis, segments, coriolis)
    base_columns = forcing.shape[1]
    if fins is not None:
        if fins.profiles.shape[0] != forcing.shape[0]:
            raise ValueError(
                f"FinForcing has {fins.profiles.shape[0]} rows for {forcing.shape[0]} segments"
            )
        forcing = np.hstack([forcing, fins.profiles])
    durations = segments.durations_s
    a, b, c = int(axis), (int(axis) + 1) % 3, (int(axis) + 2) % 3
    e_a = np.eye(3)[a]
    fixed_scales = as_vector([drag_scale, thrust_scale], 2, "[drag_scale, thrust_scale]")
    pose_i, velocity_i = keys_i.pose, keys_i.velocity
    pose_j, velocity_j, current = keys_j.pose, keys_j.velocity, keys_i.current
    keys = [pose_i, velocity_i, pose_j, velocity_j, current]
    if scales_key is not None:
        keys.append(scales_key)

    def error(
        _: gtsam.CustomFactor, values: gtsam.Values, H: gtsam.JacobianVector | None
    ) -> FloatArray:
        R_i = values.atPose3(pose_i).rotation().matrix()
        R_j = values.atPose3(pose_j).rotation().matrix()
        c_n = values.atPoint3(current)
        nu_i = R_i.T @ (values.atPoint3(velocity_i) - c_n)
        nu_j = R_j.T @ (values.atPoint3(velocity_j) - c_n)
        k_d, k_t = values.atVector(scales_key) if scales_key is not None else fixed_scales
        forcing_scales = np.array([k_t, nu_i[b], nu_i[c]][:base_columns])
        if fins is not None:
            fin_scales, D_fin_scales_dnu = fins.scales(nu_i)
            forcing_scales = np.concatenate([forcing_scales, fin_scales])
        result = integrate_axis_speed(
            params,
            nu_i[a],
            durations,
            forcing,
            forcing_scales=forcing_scales,
            drag_scale=k_d,
            max_step_s=step,
        )
        if H is not None:
            D_pred_dnu_i = result.d_speed_d_initial * e_a
            if base_columns == 3:
                D_pred_dnu_i[b] += result.d_speed_d_forcing_scales[1]
                D_pred_dnu_i[c] += result.d_speed_d_forcing_scales[2]
            if fins is not None:
                D_pred_dnu_i += result.d_speed_d_forcing_scales[base_columns:] @ D_fin_scales_dnu
            D_pred_dv_i = D_pred_dnu_i @ R_i.T
            H[0] = np.hstack([-D_pred_dnu_i @ skew(nu_i), np.zeros(3)]).reshape(1, 6)
            H[1] = -D_pred_dv_i.reshape(1, 3)
            H[2] = np.hstack([e_a @ skew(nu_j), np.zeros(3)]).reshape(1, 6)
            H[3] = R_j[:, a].reshape(1, 3)
            H[4] = (D_pred_dv_i - R_j[:, a]).reshape(1, 3)
            if scales_key is not None:
                H[5] = -np.array(
                    [[result.d_speed_d_drag_scale, result.d_speed_d_forcing_scales[0]]]
                )
        return np.array([nu_j[a] - result.speed])

    return gtsam.CustomFactor(noise, keys, error)
