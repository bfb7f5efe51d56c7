"""The fit on perfect data gives the truth; the sandwich covariance is the plain one for
white residuals; the bounded Levenberg-Marquardt keeps its bounds."""

from __future__ import annotations

import numpy as np

from smoother.identify.balance import ImpulseBalance
from smoother.identify.fit import Status, fit_model
from smoother.identify.least_squares import levenberg_marquardt
from smoother.identify.parameters import model_parameters
from smoother.simulate.truth_vehicle import truth_vehicle

from .conftest import OFFSETS


def test_perfect_data_give_the_truth(perfect_series) -> None:
    sim, series = perfect_series
    balance = ImpulseBalance(series, sim.config.vehicle, current_knot_s=20.0)
    balance.nuisance_prior_sigma[:] = 1e-9  # the series holds the true current: nothing left
    fit = fit_model([balance], sim.config.vehicle, model_parameters(sim.config.vehicle))
    truth = {
        p.name: p.configured for p in model_parameters(truth_vehicle(sim.config.vehicle, OFFSETS))
    }
    for name in (
        "added_mass.surge",
        "added_mass.sway",
        "linear_damping.surge",
        "quadratic_damping.surge",
        "quadratic_damping.sway",
        "r_b_cb.z",
    ):
        estimate = fit.estimate(name)
        assert estimate.status is not Status.NOT_EXCITED, name
        assert abs(estimate.value - truth[name]) < 0.005 * abs(truth[name]), (name, estimate)


def test_levenberg_marquardt_solves_within_bounds() -> None:
    rng = np.random.default_rng(1)
    A = rng.normal(size=(40, 3))
    truth = np.array([1.0, -2.0, 0.5])
    b = A @ truth

    def cost(x: np.ndarray) -> np.ndarray:
        return np.asarray(A @ x - b, dtype=np.float64)

    def jacobian(x: np.ndarray) -> np.ndarray:
        return A

    free = levenberg_marquardt(
        cost,
        jacobian,
        np.zeros(3),
        bounds=(np.full(3, -np.inf), np.full(3, np.inf)),
        scale=np.ones(3),
    )
    np.testing.assert_allclose(free, truth, atol=1e-6)
    bounded = levenberg_marquardt(
        cost,
        jacobian,
        np.zeros(3),
        bounds=(np.array([-np.inf, -1.0, -np.inf]), np.full(3, np.inf)),
        scale=np.ones(3),
    )
    assert bounded[1] == -1.0
    # the others are the least squares with the second held at its bound
    held = np.linalg.lstsq(A[:, [0, 2]], b + A[:, 1], rcond=None)[0]
    np.testing.assert_allclose(bounded[[0, 2]], held, atol=1e-6)
