"""The speed factors' axis models integrate exactly the vehicle model's decoupled dynamics.

For a level vehicle moving in pure surge with a pure surge force, the 6-DOF
model ``nu_dot = M^-1 (tau - C nu - D nu - g)`` (smoother.vehicle) stays in
surge, and its surge component is the decoupled ODE that
``factors.axis_integration.predict_axis_speed`` integrates with the parameters
of :func:`smoother.graph.axis_model.axis_parameters`. Both must give the same
numbers over the same held-thrust profile.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from factors.axis_integration import ThrustSegments, predict_axis_speed
from factors.axis_parameters import Axis
from smoother.graph.axis_model import axis_parameters
from smoother.vehicle import HydrodynamicModel
from tests.vehicle_fixtures import falcon_vehicle

LEVEL_Q_WXYZ = np.array([1.0, 0.0, 0.0, 0.0])


def integrate_vehicle_model(
    model: HydrodynamicModel, u0: float, segments: ThrustSegments
) -> np.ndarray:
    """The full 6-DOF nu after the profile, thrust held per segment (scipy, rtol 1e-11)."""
    nu = np.array([u0, 0.0, 0.0, 0.0, 0.0, 0.0])
    for duration, force in zip(segments.durations_s, segments.force_n, strict=True):
        tau = np.array([force, 0.0, 0.0, 0.0, 0.0, 0.0])
        solution = solve_ivp(
            lambda _t, x, tau=tau: model.nu_dot(x, LEVEL_Q_WXYZ, tau),
            (0.0, float(duration)),
            nu,
            method="DOP853",
            rtol=1e-11,
            atol=1e-12,
        )
        nu = solution.y[:, -1]
    return nu


@pytest.mark.parametrize("u0", [0.0, 0.4, 1.2, -0.3])
def test_surge_factor_equals_vehicle_model(u0: float) -> None:
    model = HydrodynamicModel(falcon_vehicle())
    rng = np.random.default_rng(3)
    segments = ThrustSegments(
        durations_s=rng.uniform(0.02, 0.12, size=12),
        force_n=rng.uniform(-150.0, 350.0, size=12),
    )
    nu = integrate_vehicle_model(model, u0, segments)
    np.testing.assert_allclose(nu[1:], 0.0, atol=1e-12)  # pure surge stays pure surge
    predicted = predict_axis_speed(axis_parameters(model, Axis.SURGE), u0, segments)
    assert predicted.speed == pytest.approx(nu[0], abs=1e-6)


@pytest.mark.parametrize(
    ("axis", "expected"),
    [(Axis.SURGE, (108.0, 30.0, 140.0)), (Axis.SWAY, (123.0, 40.0, 200.0))],
)
def test_axis_parameters_are_the_diagonal_terms(axis: Axis, expected: tuple[float, ...]) -> None:
    """Falcon: mass 73 kg plus the added mass of the axis, and the configured drag."""
    params = axis_parameters(HydrodynamicModel(falcon_vehicle()), axis)
    assert (params.mass, params.linear_drag, params.quadratic_drag) == expected
