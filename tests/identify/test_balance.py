"""The impulse balance of eq. 5b: zero for the truth vehicle on the truth, the same dynamics
as the vehicle model, and its Jacobian against central differences."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from smoother.identify.balance import ImpulseBalance
from smoother.identify.parameters import configured_values, model_parameters, with_parameters
from smoother.identify.series import MissionSeries
from smoother.simulate import Simulation
from smoother.simulate.truth_vehicle import truth_vehicle
from smoother.vehicle import HydrodynamicModel

from .conftest import OFFSETS


def _balance(perfect_series) -> tuple[Simulation, ImpulseBalance]:
    sim, series = perfect_series
    return sim, ImpulseBalance(series, sim.config.vehicle, current_knot_s=20.0)


def test_the_truth_vehicle_balances_the_truth(perfect_series) -> None:
    sim, balance = _balance(perfect_series)
    truth = HydrodynamicModel(truth_vehicle(sim.config.vehicle, OFFSETS))
    current = np.zeros(balance.nuisance_size)  # the truth's own current is in the series
    series = replace(balance.series, v_b=balance.series.v_b - _body_current(balance))
    exact = ImpulseBalance(series, sim.config.vehicle, current_knot_s=20.0)
    r_truth = exact.residuals(truth, current)
    r_configured = exact.residuals(HydrodynamicModel(sim.config.vehicle), current)
    rms_truth = np.sqrt(np.mean(r_truth**2, axis=0))
    rms_configured = np.sqrt(np.mean(r_configured**2, axis=0))
    assert np.all(rms_truth < 0.002 * rms_configured), (rms_truth, rms_configured)


def _body_current(balance: ImpulseBalance) -> np.ndarray:
    series = balance.series
    from smoother.quaternions import to_rotation_matrices

    R_nb = to_rotation_matrices(series.q_nb_wxyz)
    result: np.ndarray = np.einsum("nji,nj->ni", R_nb, series.c_n)
    return result


def test_the_generalised_force_is_the_vehicle_models(perfect_series) -> None:
    sim, balance = _balance(perfect_series)
    vehicle = replace(
        truth_vehicle(sim.config.vehicle, OFFSETS),
        r_b_cg=np.array([0.01, -0.02, 0.03]),
        thrusters=tuple(replace(t, time_constant=0.05) for t in sim.config.vehicle.thrusters),
    )
    model = HydrodynamicModel(vehicle)
    nuisance = np.zeros(balance.nuisance_size)
    nu_r = balance.relative_velocity(nuisance)
    force = balance.generalised_force(model, nu_r, np.zeros(2))
    tau = balance.thrust(0.05)
    q = balance.series.q_nb_wxyz
    for i in range(0, len(balance.series), 500):
        expected = model.nu_dot(nu_r[i], q[i], tau[i])
        np.testing.assert_allclose(model.M_inv @ force[i], expected, rtol=1e-9, atol=1e-12)


def test_the_jacobian_matches_central_differences(perfect_series) -> None:
    sim, balance = _balance(perfect_series)
    series = replace(balance.series, windows=balance.series.windows[::7])
    balance = ImpulseBalance(series, sim.config.vehicle, current_knot_s=20.0)
    parameters = model_parameters(sim.config.vehicle)
    x = configured_values(parameters)
    x[-1] = 0.05  # a time constant inside its bounds
    rng = np.random.default_rng(0)
    z = balance.nuisance_prior_mean + rng.normal(0.0, 0.03, balance.nuisance_size)

    def residuals(theta: np.ndarray, nuisance: np.ndarray) -> np.ndarray:
        model = HydrodynamicModel(with_parameters(sim.config.vehicle, parameters, theta))
        return balance.residuals(model, nuisance)

    model = HydrodynamicModel(with_parameters(sim.config.vehicle, parameters, x))
    analytic = balance.jacobian(model, parameters, z)
    numeric = []
    for i in range(x.shape[0]):
        h = 1e-5 * max(1.0, abs(x[i]))
        up, down = x.copy(), x.copy()
        up[i] += h
        down[i] -= h
        numeric.append((residuals(up, z) - residuals(down, z)) / (2.0 * h))
    for i in range(z.shape[0]):
        up, down = z.copy(), z.copy()
        up[i] += 1e-6
        down[i] -= 1e-6
        numeric.append((residuals(x, up) - residuals(x, down)) / 2e-6)
    numeric_jacobian = np.stack(numeric, axis=2)
    scale = np.max(np.abs(numeric_jacobian), axis=(0, 1))
    error = np.max(np.abs(analytic - numeric_jacobian), axis=(0, 1))
    time_constant = len(parameters) - 1  # itself a central difference of the thrust
    assert error[time_constant] < 1e-3 * scale[time_constant]
    others = np.delete(np.arange(error.shape[0]), time_constant)
    assert np.all(error[others] < 1e-6 * np.maximum(scale[others], 1.0)), error[others]


def _velocity_error_residuals(
    sim: Simulation, series: MissionSeries, error: np.ndarray
) -> np.ndarray:
    """The residuals of the configured model with ``error`` (N, 3) added to ``v_b``."""
    balance = ImpulseBalance(
        replace(series, v_b=series.v_b + error), sim.config.vehicle, current_knot_s=20.0
    )
    return balance.residuals(HydrodynamicModel(sim.config.vehicle), balance.nuisance_prior_mean)


def test_the_data_sensitivities_match_central_differences(perfect_series) -> None:
    sim, series = perfect_series
    series = replace(series, windows=series.windows[::7])  # apart: no shared ends
    balance = ImpulseBalance(series, sim.config.vehicle, current_knot_s=20.0)
    model = HydrodynamicModel(sim.config.vehicle)
    inside = balance.data_sensitivity(model, balance.nuisance_prior_mean)
    ends = balance.endpoint_sensitivity(model)
    step = 1e-6  # below the velocities where |v| v bends
    for axis in range(3):
        constant = np.zeros((len(series), 3))
        constant[:, axis] = step  # the same error throughout: the windows' ends cancel
        numeric = (
            _velocity_error_residuals(sim, series, constant)
            - _velocity_error_residuals(sim, series, -constant)
        ) / (2.0 * step)
        np.testing.assert_allclose(numeric, inside[:, :, axis], rtol=1e-5, atol=1e-6)
        at_end = np.zeros((len(series), 3))
        at_end[series.windows[:, 1], axis] = step  # at each window's end sample only
        numeric = (
            _velocity_error_residuals(sim, series, at_end)
            - _velocity_error_residuals(sim, series, -at_end)
        ) / (2.0 * step)
        # plus the end sample's half step of the integral: dt/2 d n / d v, a few per cent
        scale = np.max(np.abs(ends[:, axis]))
        assert np.max(np.abs(numeric - ends[:, axis][None, :])) < 0.05 * scale
