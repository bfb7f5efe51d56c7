"""Without the DVL the position sigmas grow from the initial sigma, at most as fast as the
velocity sigmas allow.

Nothing observes the horizontal position but the prior at the first keyframe, so its
smoothed marginal must start at ``initial_position_sigma``, never shrink, and obey the
triangle inequality of standard deviations, ``sigma_p(t_k) <= sigma_p(t_0) + sum_j
sigma_v(t_j) dt_j`` (``p_k = p_0 + sum_j v_j dt_j``; the larger sigma of each interval's ends),
and the causal estimate must stay inside the same kind of bound: a near-singular
information matrix shows up as sigmas of kilometres or more.
"""

from __future__ import annotations

import numpy as np
import pytest

from smoother.estimate import Estimate
from smoother.graph.options import SmootherOptions
from smoother.graph.run import SmootherResult, run_isam2
from smoother.simulate import Simulation


@pytest.fixture(scope="module")
def without_dvl(lake_short: Simulation) -> SmootherResult:
    return run_isam2(lake_short.sensor_data, lake_short.config, SmootherOptions(use_dvl=False))


def _horizontal(cov: np.ndarray) -> np.ndarray:
    sigma: np.ndarray = np.sqrt(cov[:, 0, 0] + cov[:, 1, 1])
    return sigma


def _velocity_bound(estimate: Estimate) -> np.ndarray:
    """``sigma_p(t_0) + sum_j max(sigma_v(t_j), sigma_v(t_j+1)) dt_j`` (horizontal, m)."""
    sigma_v = _horizontal(estimate.cov_v_n)
    dt_s = np.diff(estimate.t_ns) * 1e-9
    steps = np.maximum(sigma_v[:-1], sigma_v[1:]) * dt_s
    bound: np.ndarray = _horizontal(estimate.cov_p_n)[0] + np.concatenate([[0.0], np.cumsum(steps)])
    return bound


def test_smoothed_sigmas_grow_from_the_initial_sigma(without_dvl: SmootherResult):
    smoothed = without_dvl.smoothed
    sigma = smoothed.sigma_p_n[:, :2]
    initial = SmootherOptions().initial_position_sigma
    np.testing.assert_allclose(sigma[0], initial, rtol=1e-3)
    assert np.all(np.diff(_horizontal(smoothed.cov_p_n)) > 0.0)
    assert np.all(_horizontal(smoothed.cov_p_n) <= _velocity_bound(smoothed) * (1.0 + 1e-6))
    # 60 s at a velocity sigma of a few cm/s: metres, not kilometres
    assert 0.3 < smoothed.final_horizontal_sigma_m() < 5.0


def test_causal_sigmas_stay_physical(without_dvl: SmootherResult):
    causal = without_dvl.causal
    sigma = _horizontal(causal.cov_p_n)
    assert np.all(np.isfinite(sigma))
    assert np.all(sigma <= _velocity_bound(causal) * (1.0 + 1e-6))
    assert sigma.max() < 5.0
