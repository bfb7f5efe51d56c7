"""Estimator honesty when the DVL is missing (class 8): the final horizontal error lies
within 3 sigma of the estimator's own final horizontal sigma.

The no-DVL cases of docs/results.md on a 60 s lake transect (realistic sensors, model
mismatch): the kinematic EKF and its RTS smoother (paper and extended mode, whose
position is IMU-only dead reckoning: :mod:`smoother.ekf.unaided`), the hydrodynamic EKF
(paper and extended mode), the smoother; and the same mission with every DVL report flagged invalid.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from smoother.estimate import Estimate, EstimatorOptions
from smoother.pipeline.registry import run_estimator
from smoother.simulate import Simulation, run_scenario
from smoother.streams import SensorData

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def lake() -> Simulation:
    return run_scenario("lake-transect", seed=3, duration_s=60.0)


def _all_dvl_invalid(data: SensorData) -> SensorData:
    assert data.dvl is not None
    dvl = dataclasses.replace(data.dvl, valid=np.zeros(len(data.dvl), dtype=bool))
    return dataclasses.replace(data, dvl=dvl)


def _error_in_sigmas(estimate: Estimate, sim: Simulation) -> float:
    truth = sim.truth.at(estimate.t_ns[-1:])
    error = float(np.linalg.norm(estimate.p_n[-1, :2] - truth.p_n[0, :2]))
    return error / estimate.final_horizontal_sigma_m()


CASES = [
    ("ekf-kinematic", EstimatorOptions(use_dvl=False)),
    ("ekf-kinematic", EstimatorOptions(use_dvl=False, extended=True)),
    ("rts-kinematic", EstimatorOptions(use_dvl=False)),
    ("ekf-hydro", EstimatorOptions(use_dvl=False)),
    ("ekf-hydro", EstimatorOptions(use_dvl=False, extended=True)),
    ("isam2", EstimatorOptions(use_dvl=False)),
]


@pytest.mark.parametrize(
    ("estimator", "options"),
    CASES,
    ids=[f"{name}-{'extended' if o.extended else 'paper'}" for name, o in CASES],
)
def test_no_dvl_final_error_within_three_sigma(lake, estimator, options):
    estimate = run_estimator(lake.sensor_data, lake.config, estimator, options)
    assert _error_in_sigmas(estimate, lake) < 3.0


@pytest.mark.parametrize("estimator", ["ekf-kinematic", "ekf-hydro", "isam2"])
def test_every_dvl_report_invalid_final_error_within_three_sigma(lake, estimator):
    data = _all_dvl_invalid(lake.sensor_data)
    estimate = run_estimator(data, lake.config, estimator, EstimatorOptions())
    assert _error_in_sigmas(estimate, lake) < 3.0


def test_dvl_aided_kinematic_sigma_is_not_inflated(lake):
    """Between DVL reports the free-inertial growth is negligible: the aided filter keeps its
    own sigma (below a metre over 60 s)."""
    estimate = run_estimator(lake.sensor_data, lake.config, "ekf-kinematic", EstimatorOptions())
    assert estimate.final_horizontal_sigma_m() < 1.0


def test_free_inertial_growth_accumulates_over_unaided_intervals():
    from smoother.ekf.unaided import free_inertial_variance, unaided_growth
    from tests.vehicle_fixtures import falcon_config

    imu = falcon_config().sensors.imu
    ns = 1_000_000_000
    t = np.arange(0, 41, dtype=np.int64) * ns
    fixes = np.array([10 * ns, 20 * ns], dtype=np.int64)  # aided at 10 s and 20 s only
    growth = unaided_growth(t, fixes, imu, 9.81)
    assert np.all(np.diff(growth) >= 0.0)
    first = float(free_inertial_variance(np.array([10.0]), imu, 9.81)[0])
    assert growth[20] == pytest.approx(2 * first)  # two closed 10 s intervals
    assert growth[40] == pytest.approx(
        2 * first + free_inertial_variance(np.array([20.0]), imu, 9.81)[0]
    )
