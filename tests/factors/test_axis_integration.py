"""Axis speed integration: RK4 against a reference ODE solve, forward sensitivities against
central differences, the steady state, and the parameter checks."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from factors.axis_integration import ThrustSegments, integrate_axis_speed, predict_axis_speed
from factors.axis_parameters import AxisParameters
from tests.factors.helpers import AXIS_PARAMS as PARAMS
from tests.factors.helpers import THRUST_SEGMENTS as SEGMENTS


def _reference_speed(
    u0: float, durations: np.ndarray, forcing: np.ndarray, scales: np.ndarray, drag_scale: float
) -> float:
    """The same ODE solved segment by segment with solve_ivp (rtol 1e-10)."""
    u = u0
    for duration, force in zip(durations, forcing @ scales, strict=True):

        def rhs(_: float, y: np.ndarray, force: float = force) -> np.ndarray:
            drag = PARAMS.linear_drag * y + PARAMS.quadratic_drag * np.abs(y) * y
            return np.asarray((force - drag_scale * drag) / PARAMS.mass, dtype=np.float64)

        u = float(
            solve_ivp(rhs, (0.0, duration), [u], method="DOP853", rtol=1e-10, atol=1e-12).y[0, -1]
        )
    return u


@pytest.mark.parametrize(("u0", "drag_scale", "thrust_scale"), [(0.3, 1.0, 1.0), (-0.8, 1.2, 0.85)])
def test_prediction_matches_reference_integration(
    u0: float, drag_scale: float, thrust_scale: float
) -> None:
    predicted = predict_axis_speed(PARAMS, u0, SEGMENTS, drag_scale, thrust_scale)
    reference = _reference_speed(
        u0,
        SEGMENTS.durations_s,
        SEGMENTS.force_n.reshape(-1, 1),
        np.array([thrust_scale]),
        drag_scale,
    )
    assert abs(predicted.speed - reference) < 1e-6


def test_general_forcing_matches_reference_integration() -> None:
    rng = np.random.default_rng(0)
    forcing = np.column_stack(
        [SEGMENTS.force_n, 40.0 * rng.normal(size=(SEGMENTS.force_n.size, 2))]
    )
    scales = np.array([0.9, 0.4, -0.2])
    result = integrate_axis_speed(
        PARAMS, 0.5, SEGMENTS.durations_s, forcing, forcing_scales=scales, drag_scale=1.1
    )
    reference = _reference_speed(0.5, SEGMENTS.durations_s, forcing, scales, 1.1)
    assert abs(result.speed - reference) < 1e-6


def test_sensitivities_equal_central_differences() -> None:
    rng = np.random.default_rng(1)
    forcing = np.column_stack(
        [SEGMENTS.force_n, 40.0 * rng.normal(size=(SEGMENTS.force_n.size, 2))]
    )
    u0, drag_scale, scales = 0.2, 1.1, np.array([0.9, 0.4, -0.2])

    def speed(u: float, drag: float, forcing_scales: np.ndarray) -> float:
        return integrate_axis_speed(
            PARAMS, u, SEGMENTS.durations_s, forcing, forcing_scales=forcing_scales, drag_scale=drag
        ).speed

    h = 1e-6
    result = integrate_axis_speed(
        PARAMS, u0, SEGMENTS.durations_s, forcing, forcing_scales=scales, drag_scale=drag_scale
    )
    d_u0 = (speed(u0 + h, drag_scale, scales) - speed(u0 - h, drag_scale, scales)) / (2 * h)
    d_drag = (speed(u0, drag_scale + h, scales) - speed(u0, drag_scale - h, scales)) / (2 * h)
    d_scales = [
        (speed(u0, drag_scale, scales + h * e) - speed(u0, drag_scale, scales - h * e)) / (2 * h)
        for e in np.eye(3)
    ]
    assert result.d_speed_d_initial == pytest.approx(d_u0, rel=1e-7)
    assert result.d_speed_d_drag_scale == pytest.approx(d_drag, rel=1e-7)
    np.testing.assert_allclose(result.d_speed_d_forcing_scales, d_scales, rtol=1e-7)
    predicted = predict_axis_speed(PARAMS, u0, SEGMENTS, drag_scale, 0.9)
    single = integrate_axis_speed(
        PARAMS,
        u0,
        SEGMENTS.durations_s,
        SEGMENTS.force_n.reshape(-1, 1),
        forcing_scales=np.array([0.9]),
        drag_scale=drag_scale,
    )
    assert predicted.d_speed_d_initial == single.d_speed_d_initial
    np.testing.assert_array_equal(
        predicted.d_speed_d_scales,
        [single.d_speed_d_drag_scale, single.d_speed_d_forcing_scales[0]],
    )


def test_steady_state_is_the_drag_balance() -> None:
    """Long constant thrust converges to X = X_u u + X_uu u^2."""
    force = 200.0
    u_steady = (
        -PARAMS.linear_drag + np.sqrt(PARAMS.linear_drag**2 + 4 * PARAMS.quadratic_drag * force)
    ) / (2 * PARAMS.quadratic_drag)
    segments = ThrustSegments(np.array([60.0]), np.array([force]))
    assert predict_axis_speed(PARAMS, 0.0, segments).speed == pytest.approx(u_steady, rel=1e-9)


def test_invalid_inputs_raise() -> None:
    with pytest.raises(ValueError, match="mass"):
        AxisParameters(mass=0.0, linear_drag=1.0, quadratic_drag=1.0)
    with pytest.raises(ValueError, match="quadratic_drag"):
        AxisParameters(mass=10.0, linear_drag=1.0, quadratic_drag=-1.0)
    with pytest.raises(ValueError, match="equal length"):
        ThrustSegments(np.array([0.1, 0.1]), np.array([1.0]))
    with pytest.raises(ValueError, match="positive"):
        ThrustSegments(np.array([0.1, 0.0]), np.array([1.0, 2.0]))
