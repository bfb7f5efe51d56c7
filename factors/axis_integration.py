"""RK4 integration of one body axis' speed with its forward sensitivities.

Integrates the decoupled axis model of :mod:`factors.axis_parameters` with
piecewise-constant forcing and a drag scale ``k_d``::

    m u_dot = sum_p s_p F_p - k_d (d_l u + d_q |u| u)

``F_p`` (N) are force profiles held over each segment (thrust, and for the
coupled factor the Coriolis forces per m/s of the other speeds) and ``s_p``
their dimensionless scales (the thrust scale ``k_t``, the other speeds).

Each segment is split into ``ceil(duration / max_step)`` equal RK4 steps (at
least one), and the sensitivities ``d u / d u_0``, ``d u / d k_d`` and
``d u / d s_p`` are propagated with the same RK4 stages (forward
sensitivity): the stages of the variational equation ``S_dot = J(u) S + c``,
``J = -(l + 2 q |u|)``, evaluated at the stage speeds. For explicit
Runge-Kutta methods this is the exact derivative of the discrete map, so a
factor's Jacobians are exact for the computed prediction. A step in which the
speed changes sign is redone as :data:`ZERO_CROSSING_REFINEMENT` steps:
``|u| u`` has a kink at zero that limits RK4 to third order there (the map
switches scheme where the coarse step's sign pattern changes; the jump there is
of the order of the coarse step's error, about 1e-8 m/s for a 50 ms step
decelerating at 2 m/s^2, 1e-6 m/s at 9 m/s^2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from factors._linalg import FloatArray, positive
from factors.axis_parameters import AxisParameters

#: Default longest RK4 step (s).
MAX_STEP_S = 0.05

#: Steps that replace one RK4 step in which the speed changes sign.
ZERO_CROSSING_REFINEMENT = 16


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


class AxisSpeedPrediction(NamedTuple):
    """Predicted speed (m/s) at the interval end and its derivatives.

    ``d_speed_d_scales`` is ``[d/d drag_scale, d/d thrust_scale]`` (m/s).
    """

    speed: float
    d_speed_d_initial: float
    d_speed_d_scales: FloatArray


class AxisIntegration(NamedTuple):
    """End speed (m/s) of :func:`integrate_axis_speed` and its derivatives.

    ``d_speed_d_initial`` (dimensionless), ``d_speed_d_drag_scale`` (m/s),
    ``d_speed_d_forcing_scales`` (P,), m/s per unit of each scale.
    """

    speed: float
    d_speed_d_initial: float
    d_speed_d_drag_scale: float
    d_speed_d_forcing_scales: FloatArray


class _Rk4Step(NamedTuple):
    """One RK4 step of :func:`_rk4_step` and its forward sensitivities.

    ``speed``: end speed (m/s); ``gain``: ``d speed / d start speed``;
    ``held_input``: response of the end speed to a unit acceleration held over
    the step, from zero (s); ``drag``: response to the drag scale, from zero
    (m/s); ``crosses_zero``: whether the speed changes sign within the step.
    """

    speed: float
    gain: float
    held_input: float
    drag: float
    crosses_zero: bool


def _rk4_step(
    u: float,
    h: float,
    acceleration: float,
    coefficients: tuple[float, float, float, float],
) -> _Rk4Step:
    """One RK4 step of ``u_dot = a - (l + q |u|) u`` over ``h`` seconds with its sensitivities.

    ``acceleration`` ``a`` (m/s^2) is held over the step; ``coefficients`` are
    ``(l, q)`` (1/s, 1/m) at the current drag scale, then at drag scale 1. The
    sensitivities are the RK4 stages of the variational equation (module
    docstring).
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
    return _Rk4Step(end, gain, held_input, drag, crosses_zero)


def integrate_axis_speed(
    params: AxisParameters,
    u0: float,
    durations_s: FloatArray,
    forcing_n: FloatArray,
    *,
    forcing_scales: FloatArray,
    drag_scale: float,
    max_step_s: float = MAX_STEP_S,
) -> AxisIntegration:
    """Integrate ``m u_dot = sum_p s_p F[k, p] - k_d (d_l u + d_q |u| u)`` over the segments.

    ``durations_s`` (N,) seconds; ``forcing_n`` (N, P): force profiles (N) held
    over each segment, combined with the scales ``forcing_scales`` (P,);
    returns the end speed and its derivatives with respect to ``u0`` (m/s),
    ``drag_scale`` and each forcing scale (module docstring).
    """
    if forcing_n.ndim != 2 or forcing_n.shape != (durations_s.size, forcing_scales.size):
        raise ValueError(
            f"forcing_n must have shape ({durations_s.size}, {forcing_scales.size}) "
            f"(segments, forcing scales), got {forcing_n.shape}"
        )
    inverse_mass = 1.0 / params.mass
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
            if step.crosses_zero:
                fine_h = h / ZERO_CROSSING_REFINEMENT
                steps, fine_u = [], u
                for _ in range(ZERO_CROSSING_REFINEMENT):
                    steps.append(_rk4_step(fine_u, fine_h, acceleration, coefficients))
                    fine_u = steps[-1].speed
            for fine in steps:
                u = fine.speed
                d_drag = fine.gain * d_drag + fine.drag
                held = fine.gain * held + fine.held_input
                gain *= fine.gain
        segment_gains[k], segment_inputs[k] = gain, held
    later_gains = np.ones_like(segment_gains)
    later_gains[:-1] = np.cumprod(segment_gains[::-1])[::-1][1:]
    d_forcing = (segment_inputs * later_gains * inverse_mass) @ forcing_n
    return AxisIntegration(u, float(np.prod(segment_gains)), d_drag, d_forcing)


def predict_axis_speed(
    params: AxisParameters,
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
