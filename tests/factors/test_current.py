"""Water-current random walk and prior: noise levels, Jacobians, NEES of a chain."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from factors.current import current_prior_factor, current_random_walk_factor
from factors.testing import check_factor_jacobians
from tests.factors.helpers import mean_nees_band, solve_and_nees

C = gtsam.symbol_shorthand.C


@pytest.mark.parametrize("step", [1e-6, 0.3])
def test_random_walk_sigma_grows_with_the_square_root_of_dt(step: float) -> None:
    factor = current_random_walk_factor(C(0), C(1), 4.0, q_horizontal=0.05, q_vertical=1e-4)
    np.testing.assert_allclose(factor.noiseModel().sigmas(), [0.1, 0.1, 2e-4])
    values = gtsam.Values()
    values.insert(C(0), np.array([0.1, 0.2, 0.0]))
    values.insert(C(1), np.array([0.1, 0.2, 0.0]) + step * np.array([1.0, -1.5, 0.05]))
    np.testing.assert_allclose(factor.unwhitenedError(values), step * np.array([1.0, -1.5, 0.05]))
    check_factor_jacobians(factor, values)


@pytest.mark.parametrize("scale", [1e-6, 1.0])
def test_prior_is_zero_mean_and_pins_the_vertical(scale: float) -> None:
    factor = current_prior_factor(C(0))
    np.testing.assert_allclose(factor.noiseModel().sigmas(), [0.5, 0.5, 1e-3])
    values = gtsam.Values()
    values.insert(C(0), scale * np.array([0.3, -0.4, 0.002]))
    np.testing.assert_allclose(factor.unwhitenedError(values), scale * np.array([0.3, -0.4, 0.002]))
    check_factor_jacobians(factor, values)


def test_invalid_inputs_raise() -> None:
    with pytest.raises(ValueError, match="dt"):
        current_random_walk_factor(C(0), C(1), 0.0, q_horizontal=0.05)
    with pytest.raises(ValueError, match="sigma_horizontal"):
        current_prior_factor(C(0), sigma_horizontal=-0.5)


KEYFRAMES, DT, Q_H, Q_V = 6, 2.0, 0.05, 1e-4
OBSERVED = {2: 0.05, 5: 0.05}  # keyframe -> sigma of a direct current observation (m/s)
SEEDS = range(40)


def _chain_nees(seed: int, claimed_q: float) -> float:
    """Truth drawn from the prior and the walk; two keyframes observe the current directly."""
    rng = np.random.default_rng(seed)
    walk = np.array([Q_H, Q_H, Q_V]) * np.sqrt(DT)
    current = np.array([0.5, 0.5, 1e-3]) * rng.normal(size=3)
    graph, truth, initial = gtsam.NonlinearFactorGraph(), gtsam.Values(), gtsam.Values()
    graph.add(current_prior_factor(C(0)))
    for k in range(KEYFRAMES):
        if k:
            current = current + walk * rng.normal(size=3)
            graph.add(
                current_random_walk_factor(
                    C(k - 1), C(k), DT, q_horizontal=claimed_q, q_vertical=Q_V
                )
            )
        if k in OBSERVED:
            sigma = OBSERVED[k]
            graph.add(
                gtsam.PriorFactorPoint3(
                    C(k),
                    current + sigma * rng.normal(size=3),
                    gtsam.noiseModel.Isotropic.Sigma(3, sigma),
                )
            )
        truth.insert(C(k), current)
        initial.insert(C(k), np.zeros(3))
    return solve_and_nees(graph, initial, truth, [C(k) for k in range(KEYFRAMES)])


def test_nees_is_consistent() -> None:
    low, high = mean_nees_band(len(SEEDS), 3 * KEYFRAMES)
    assert low < np.mean([_chain_nees(seed, Q_H) for seed in SEEDS]) < high


def test_nees_detects_an_understated_random_walk() -> None:
    _, high = mean_nees_band(len(SEEDS), 3 * KEYFRAMES)
    assert np.mean([_chain_nees(seed, 0.4 * Q_H) for seed in SEEDS]) > high
