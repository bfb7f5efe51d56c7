"""Accuracy on the lake transect (seed 1, realistic sensors, model mismatch).

Thresholds are the product's claims (docs/results.md ## Smoother has the full-length numbers):
with the DVL, horizontal RMS at most 0.5 % of the distance travelled and at most 0.6 times the
paper's kinematic EKF; a 120 s DVL outage bridged by the surge model with at most a third of
the error growth of the same smoother without it; no DVL at all (the model calibrated on an
earlier DVL mission) within 3 %; position NEES within half and twice its dimension.
"""

from __future__ import annotations

import numpy as np
import pytest

from smoother.calibration import ModelCalibration
from smoother.estimate import Estimate, EstimatorOptions
from smoother.graph.options import SmootherOptions, with_model_calibration
from smoother.graph.run import SmootherResult, run_isam2
from smoother.pipeline.registry import run_estimator
from smoother.simulate import Simulation, run_scenario

pytestmark = pytest.mark.slow

OUTAGE_S = (60.0, 180.0)


def horizontal_error(estimate: Estimate, sim: Simulation) -> np.ndarray:
    truth = sim.truth.at(estimate.t_ns)
    error: np.ndarray = np.linalg.norm(estimate.p_n[:, :2] - truth.p_n[:, :2], axis=1)
    return error


def distance(sim: Simulation, t_ns: np.ndarray) -> float:
    p = sim.truth.at(t_ns).p_n[:, :2]
    return float(np.sum(np.hypot(*np.diff(p, axis=0).T)))


def rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(values**2)))


def position_nees(estimate: Estimate, sim: Simulation) -> float:
    error = estimate.p_n - sim.truth.at(estimate.t_ns).p_n
    return float(np.mean(np.einsum("ni,nij,nj->n", error, np.linalg.inv(estimate.cov_p_n), error)))


@pytest.fixture(scope="module")
def with_dvl(lake: Simulation) -> SmootherResult:
    return run_isam2(lake.sensor_data, lake.config)


def test_with_dvl_error_is_below_half_a_percent_of_distance(with_dvl, lake):
    smoothed = with_dvl.smoothed
    assert rms(horizontal_error(smoothed, lake)) <= 0.005 * distance(lake, smoothed.t_ns)


def test_with_dvl_error_is_at_most_0_6_of_the_kinematic_ekf(with_dvl, lake):
    ekf = run_estimator(
        lake.sensor_data, lake.config, "ekf-kinematic", EstimatorOptions(output_rate_hz=None)
    )
    ours = rms(horizontal_error(with_dvl.smoothed, lake))
    assert ours <= 0.6 * rms(horizontal_error(ekf, lake))


def test_position_nees_is_consistent(with_dvl, lake):
    assert 0.5 * 3 <= position_nees(with_dvl.smoothed, lake) <= 2.0 * 3


def _outage_growth(result: SmootherResult, sim: Simulation) -> float:
    smoothed = result.smoothed
    t_s = (smoothed.t_ns - smoothed.t_ns[0]) * 1e-9
    error = horizontal_error(smoothed, sim)
    inside = (t_s >= OUTAGE_S[0]) & (t_s <= OUTAGE_S[1])
    return float(error[inside].max() - error[np.searchsorted(t_s, OUTAGE_S[0])])


def test_surge_model_bridges_a_120_s_outage(lake):
    with_model = run_isam2(
        lake.sensor_data,
        lake.config,
        SmootherOptions(dvl_outages_s=(OUTAGE_S,), compute_marginals=False),
    )
    without = run_isam2(
        lake.sensor_data,
        lake.config,
        SmootherOptions(dvl_outages_s=(OUTAGE_S,), compute_marginals=False, use_hydro=False),
    )
    assert _outage_growth(with_model, lake) <= _outage_growth(without, lake) / 3.0


def test_without_dvl_error_is_below_three_percent_of_distance(lake):
    """The model calibrated on an earlier DVL mission (another seed), then no DVL at all."""
    earlier = run_scenario("lake-transect", seed=5)
    calibration = run_isam2(
        earlier.sensor_data, earlier.config, SmootherOptions(compute_marginals=False)
    ).calibration
    options = with_model_calibration(
        SmootherOptions(use_dvl=False), ModelCalibration.from_mapping(calibration, source="seed 5")
    )
    result = run_isam2(lake.sensor_data, lake.config, options)
    smoothed = result.smoothed
    assert not result.summary["sensors"]["dvl"]
    assert rms(horizontal_error(smoothed, lake)) <= 0.03 * distance(lake, smoothed.t_ns)
