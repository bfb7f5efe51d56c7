"""Hydrodynamic speed prediction factor: thruster-driven through-water speed (paper eq. 8).

Through-water speed along body axis ``a`` (0 surge ``u_r``, 1 sway ``v_r``,
2 heave ``w_r``), m/s::

    nu_r = R_nb^T (v_n - c_n),    u_a = e_a^T nu_r

One decoupled axis of ``M nu_dot + C(nu) nu + D(nu) nu = tau`` (paper eqs. 10,
11, 16) with piecewise-constant forcing, for surge::

    m_x u_dot = k_t X_thrust - k_d (X_u u + X_uu |u| u) + F_coupling

``m_x`` (kg) includes added mass, ``X_u`` (N s/m) and ``X_uu`` (N s^2/m^2) are
the positive drag magnitudes (:class:`SurgeParameters`), ``X_thrust`` (N) the
thruster force along the axis held over each segment (computed by the caller
from the thruster inputs), and ``k_d``, ``k_t`` dimensionless drag and thrust
scales (nominal 1; optionally estimated as the ``Vector2`` variable
``[k_d, k_t]``).

``F_coupling`` is off unless :class:`CoriolisCoupling` is given. It is then the
rigid-body plus added-mass Coriolis/centripetal force of a diagonal inertia
matrix ``diag(m_x, m_y, m_z)``, ``-(omega_b x (M nu_r))_a``; for surge
``m_y v_r r - m_z w_r q``; for sway ``m_z w_r p - m_x u_r r``; for heave
``m_x u_r q - m_y v_r p``. The body rates ``(p, q, r)`` are the measured rates
held over each segment; the other two through-water speeds are those of
keyframe i held over the interval. Off-diagonal added mass (coupling through
``M``) is not modelled.

Integration: each segment is split into ``ceil(duration / max_step)`` equal
RK4 steps (at least one), and the sensitivities ``d u / d u_i``,
``d u / d k_d`` and ``d u / d`` (forcing scales) are propagated with the same
RK4 stages (forward sensitivity). For explicit Runge-Kutta methods this is the
exact derivative of the discrete map, so the factor's Jacobians are exact for
the computed prediction. A step in which the speed changes sign is redone as
16 steps: ``|u| u`` has a kink at zero that limits RK4 to third order there
(the map switches scheme where the coarse step's sign pattern changes; the
jump there is of the order of the coarse step's error, about 1e-8 m/s for a
50 ms step decelerating at 2 m/s^2, 1e-6 m/s at 9 m/s^2).

Factor on keyframes i, j: ``e = u_a(X_j, V_j, C_i) - u_a_predicted(u_a(X_i, V_i, C_i))``,
with keys ``X_i, V_i, X_j, V_j, C_i`` (the current is held over the interval)
and optionally the scales key. A CustomFactor: no built-in GTSAM factor
integrates a nonlinear drag ODE between two states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import NamedTuple

import gtsam
import numpy as np

from factors._linalg import FloatArray, as_vector, positive, skew
from factors.keys import KeyframeKeys
from factors.noise import RobustSpec, diagonal_noise

#: Default longest RK4 step (s).
MAX_STEP_S = 0.05


class Axis(IntEnum):
    """Body axis of a speed prediction (FRD)."""

    SURGE = 0
    SWAY = 1
    HEAVE = 2


@dataclass(frozen=True)
class SurgeParameters:
    """Mass and drag of one body axis (named for surge; used as-is for sway and heave).

    ``mass_x``: inertia along the axis including added mass, kg (``m - X_u_dot``);
    ``linear_drag``: ``-X_u``, N s/m; ``quadratic_drag``: ``-X_u|u|``, N s^2/m^2.
    All positive magnitudes (drag may be zero).
    """

    mass_x: float
    linear_drag: float
    quadratic_drag: float

    def __post_init__(self) -> None:
        positive(self.mass_x, "mass_x")
        for name in ("linear_drag", "quadratic_drag"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be a finite magnitude >= 0, got {value}")


@dataclass(frozen=True)
class ThrustSegments:
    """Piecewise-constant thruster force along one axis over a keyframe interval.

    ``durations_s`` (N,) seconds, each > 0; ``force_n`` (N,) newtons, held over
    the matching segment. Build from thrust samples with :mod:`factors.zoh`.
    """

    durations_s: FloatArray
    force_n: FloatArray

    def __post_init__(self) -> None:
        durations = np.asarray(self.durations_s, dtype=np.float64)
        forces = np.asarray(self.force_n, dtype=np.float64)
        if durations.ndim != 1 or durations.size == 0 or forces.shape != durations.shape:
            raise ValueError(
                "durations_s and force_n must be non-empty 1-D arrays of equal length, got "
                f"shapes {durations.shape} and {forces.shape}"
            )
        if not np.all(np.isfinite(durations) & (durations > 0.0)):
            raise ValueError("thrust segment durations must be positive and finite")
        if not np.all(np.isfinite(forces)):
            raise ValueError("thrust segment forces must be finite")
        object.__setattr__(self, "durations_s", durations)
        object.__setattr__(self, "force_n", forces)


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


class AxisSpeedPrediction(NamedTuple):
    """Predicted speed (m/s) at the interval end and its derivatives.

    ``d_speed_d_scales`` is ``[d/d drag_scale, d/d thrust_scale]`` (m/s).
    """

    speed: float
    d_speed_d_initial: float
    d_speed_d_scales: FloatArray


class AxisIntegration(NamedTuple):
    """End speed (m/s) of :func:`integrate_axis_speed` and its derivatives."""

    speed: float
    d_speed_d_initial: float
    d_speed_d_drag_scale: float
    d_speed_d_forcing_scales: FloatArray


#: Steps that replace one RK4 step in which the speed changes sign.
ZERO_CROSSING_REFINEMENT = 16

_Step = tuple[float, float, float, float, bool]


def _rk4_step(
    u: float,
    h: float,
    acceleration: float,
    coefficients: tuple[float, float, float, float],
) -> _Step:
    """One RK4 step of ``u_dot = a - (l + q |u|) u`` with its forward sensitivities.

    ``coefficients`` are ``(l, q)`` at the current drag scale, then at drag scale 1.

    Returns the end speed, ``d end / d start``, the response to a unit held
    acceleration and to the drag scale (both from zero), and whether the
    speed changes sign within the step. The sensitivities are the RK4 stages of
    the variational equation ``S_dot = J(u) S + c`` with ``J = -(l + 2 q |u|)``
    evaluated at the same stage speeds.
    """
    linear, quadratic, linear_per_scale, quadratic_per_scale = coefficients
    half = 0.5 * h
    a1 = abs(u)
    r1 = acceleration - (linear + quadratic * a1) * u
    u2 = u + half * r1
    a2 = abs(u2)
    r2 = acceleration - (linear + quadratic * a2) * u2
    u3 = u + half * r2
    a3 = abs(u3)
    r3 = acceleration - (linear + quadratic * a3) * u3
    u4 = u + h * r3
    a4 = abs(u4)
    r4 = acceleration - (linear + quadratic * a4) * u4
    end = u + h / 6.0 * (r1 + 2.0 * r2 + 2.0 * r3 + r4)
    j1 = -(linear + 2.0 * quadratic * a1)
    j2 = -(linear + 2.0 * quadratic * a2)
    j3 = -(linear + 2.0 * quadratic * a3)
    j4 = -(linear + 2.0 * quadratic * a4)
    g2 = j2 * (1.0 + half * j1)
    g3 = j3 * (1.0 + half * g2)
    g4 = j4 * (1.0 + h * g3)
    gain = 1.0 + h / 6.0 * (j1 + 2.0 * g2 + 2.0 * g3 + g4)
    i2 = j2 * half + 1.0
    i3 = j3 * half * i2 + 1.0
    i4 = j4 * h * i3 + 1.0
    held_input = h / 6.0 * (1.0 + 2.0 * i2 + 2.0 * i3 + i4)
    d1 = -(linear_per_scale + quadratic_per_scale * a1) * u
    d2 = j2 * half * d1 - (linear_per_scale + quadratic_per_scale * a2) * u2
    d3 = j3 * half * d2 - (linear_per_scale + quadratic_per_scale * a3) * u3
    d4 = j4 * h * d3 - (linear_per_scale + quadratic_per_scale * a4) * u4
    drag = h / 6.0 * (d1 + 2.0 * d2 + 2.0 * d3 + d4)
    crosses_zero = min(u, u2, u3, u4, end) < 0.0 < max(u, u2, u3, u4, end)
    return end, gain, held_input, drag, crosses_zero


def integrate_axis_speed(
    params: SurgeParameters,
    u0: float,
    durations_s: FloatArray,
    forcing_n: FloatArray,
    *,
    forcing_scales: FloatArray,
    drag_scale: float,
    max_step_s: float = MAX_STEP_S,
) -> AxisIntegration:
    """Integrate ``m u_dot = sum_p s_p F[k, p] - k_d (X_u u + X_uu |u| u)`` over the segments.

    ``forcing_n`` (N, P): force profiles (N) held over each segment, combined
    with the scales ``forcing_scales`` (P,); returns the end speed and its
    derivatives with respect to ``u0``, ``drag_scale`` and each forcing scale.
    A step in which the speed changes sign is redone as
    :data:`ZERO_CROSSING_REFINEMENT` equal steps: the kink of ``|u| u`` at 0
    limits RK4 to third order in that step.
    """
    if forcing_n.ndim != 2 or forcing_n.shape != (durations_s.size, forcing_scales.size):
        raise ValueError(
            f"forcing_n must have shape ({durations_s.size}, {forcing_scales.size}) "
            f"(segments, forcing scales), got {forcing_n.shape}"
        )
    inverse_mass = 1.0 / params.mass_x
    coefficients = (
        params.linear_drag * drag_scale * inverse_mass,
        params.quadratic_drag * drag_scale * inverse_mass,
        params.linear_drag * inverse_mass,
        params.quadratic_drag * inverse_mass,
    )
    accelerations = (forcing_n @ forcing_scales) * inverse_mass
    segment_gains = np.empty(accelerations.size)  # d u_end / d u_start of each segment
    segment_inputs = np.empty(accelerations.size)  # d u_end / d (its held acceleration)
    u = float(u0)
    d_drag = 0.0
    for k, (duration, acceleration) in enumerate(
        zip(durations_s.tolist(), accelerations.tolist(), strict=True)
    ):
        count = max(1, math.ceil(duration / max_step_s - 1e-9))
        h = duration / count
        gain, held = 1.0, 0.0
        for _ in range(count):
            step = _rk4_step(u, h, acceleration, coefficients)
            steps = [step]
            if step[4]:
                fine_h = h / ZERO_CROSSING_REFINEMENT
                steps, fine_u = [], u
                for _ in range(ZERO_CROSSING_REFINEMENT):
                    steps.append(_rk4_step(fine_u, fine_h, acceleration, coefficients))
                    fine_u = steps[-1][0]
            for u_end, step_gain, step_input, step_drag, _ in steps:
                u = u_end
                d_drag = step_gain * d_drag + step_drag
                held = step_gain * held + step_input
                gain *= step_gain
        segment_gains[k], segment_inputs[k] = gain, held
    later_gains = np.ones_like(segment_gains)
    later_gains[:-1] = np.cumprod(segment_gains[::-1])[::-1][1:]
    d_forcing = (segment_inputs * later_gains * inverse_mass) @ forcing_n
    return AxisIntegration(u, float(np.prod(segment_gains)), d_drag, d_forcing)


def predict_axis_speed(
    params: SurgeParameters,
    u0: float,
    segments: ThrustSegments,
    drag_scale: float = 1.0,
    thrust_scale: float = 1.0,
    *,
    max_step_s: float = MAX_STEP_S,
) -> AxisSpeedPrediction:
    """Speed at the end of ``segments`` from ``u0`` (m/s) under the held thrust, no coupling.

    Returns ``(u1, d u1 / d u0, [d u1 / d drag_scale, d u1 / d thrust_scale])``.
    """
    result = integrate_axis_speed(
        params,
        u0,
        segments.durations_s,
        segments.force_n.reshape(-1, 1),
        forcing_scales=np.array([thrust_scale], dtype=np.float64),
        drag_scale=drag_scale,
        max_step_s=positive(max_step_s, "max_step_s"),
    )
    scales = np.array([result.d_speed_d_drag_scale, result.d_speed_d_forcing_scales[0]])
    return AxisSpeedPrediction(result.speed, result.d_speed_d_initial, scales)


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
    params: SurgeParameters,
    *,
    sigma: float,
    axis: Axis = Axis.SURGE,
    scales_key: int | None = None,
    drag_scale: float = 1.0,
    thrust_scale: float = 1.0,
    coriolis: CoriolisCoupling | None = None,
    robust: RobustSpec | None = None,
    max_step_s: float = MAX_STEP_S,
) -> gtsam.CustomFactor:
    """Through-water speed prediction along ``axis`` from keyframe i to j.

    Keys ``keys_i.pose, keys_i.velocity, keys_j.pose, keys_j.velocity,
    keys_i.current`` and, if given, ``scales_key`` (``Vector2 [drag_scale,
    thrust_scale]``; otherwise the fixed ``drag_scale``, ``thrust_scale`` are
    used). ``sigma`` (m/s) is the prediction error over this interval.
    """
    noise = diagonal_noise(np.array([positive(sigma, "speed prediction sigma")]), robust)
    step = positive(max_step_s, "max_step_s")
    forcing = _forcing_profiles(axis, segments, coriolis)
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
        forcing_scales = np.array([k_t, nu_i[b], nu_i[c]][: forcing.shape[1]])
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
            if forcing.shape[1] == 3:
                D_pred_dnu_i[b] += result.d_speed_d_forcing_scales[1]
                D_pred_dnu_i[c] += result.d_speed_d_forcing_scales[2]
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
