"""The DVL mounting fit: its solver against a dense one, and the fit on a vehicle that
pitches (the BlueROV2 Heavy's survey)."""

from __future__ import annotations

import numpy as np
import pytest

from smoother.bag.dvl_mounting import (
    MountingFit,
    NoiseModel,
    _arrow_solve,
    configured_fits,
    explains_data,
    fit_dvl_mounting,
    proposed_rotation,
    rotation_error_deg,
)
from smoother.config.loader import load_config
from smoother.config.packaged import packaged_vehicle_path
from smoother.rotations import rpy_to_R
from smoother.simulate.mission import Simulation, run_scenario
from smoother.simulate.options import Quirks


def test_the_arrow_solve_is_the_dense_least_squares_solution() -> None:
    """Per-window data blocks, a bias prior on the first window and a random walk between
    neighbours, assembled into one dense normal matrix: the same solution."""
    rng = np.random.default_rng(5)
    K, s = 6, 3
    rows = [rng.normal(size=(12, s + 6)) for _ in range(K)]
    y = [rng.normal(size=12) for _ in range(K)]
    blocks = np.array([J.T @ J for J in rows])
    gradient = np.array([J.T @ v for J, v in zip(rows, y, strict=True)])
    prior_diag = np.zeros((K, 6))
    first = rng.uniform(0.5, 2.0, 6)
    step = rng.uniform(0.5, 2.0, (K - 1, 6))
    prior_diag[0] += first
    prior_diag[1:] += step
    prior_diag[:-1] += step
    prior_gradient = rng.normal(size=(K, 6))
    x, b, schur = _arrow_solve(
        blocks,
        gradient,
        prior_diag=prior_diag,
        prior_off=-step,
        prior_gradient=prior_gradient,
        s=s,
    )
    n = s + 6 * K
    dense = np.zeros((n, n))
    rhs = np.zeros(n)
    for c in range(K):
        index = np.concatenate([np.arange(s), s + 6 * c + np.arange(6)])
        dense[np.ix_(index, index)] += blocks[c]
        rhs[index] += gradient[c]
        local = s + 6 * c + np.arange(6)
        dense[local, local] += prior_diag[c]
        rhs[local] += prior_gradient[c]
        if c + 1 < K:
            dense[local, local + 6] -= step[c]
            dense[local + 6, local] -= step[c]
    expected = np.linalg.solve(dense, rhs)
    np.testing.assert_allclose(x, expected[:s], atol=1e-10)
    np.testing.assert_allclose(b.reshape(-1), expected[s:], atol=1e-10)
    np.testing.assert_allclose(np.linalg.inv(schur), np.linalg.inv(dense)[:s, :s], atol=1e-10)


@pytest.fixture(scope="module")
def bluerov2_survey() -> Simulation:
    """Two minutes of the BlueROV2 Heavy's survey with perfect sensors: the vehicle pitches
    at up to 0.13 rad/s in its depth changes, sampled by a 100 Hz IMU."""
    config = load_config(packaged_vehicle_path("bluerov2-heavy"))
    return run_scenario("survey", seed=3, duration_s=120.0, perfect_sensors=True, config=config)


def _fit_error_deg(sim: Simulation) -> tuple[float, MountingFit]:
    """The fit on a simulation's IMU and DVL with its configuration, and its error (deg)."""
    config = sim.config
    imu, dvl_spec, dvl = config.sensors.imu, config.sensors.dvl, sim.sensor_data.dvl
    assert dvl_spec is not None and dvl is not None
    fit = fit_dvl_mounting(
        sim.sensor_data.imu,
        dvl,
        R_b_imu=imu.mounting.R_b_s,
        t_b_imu=imu.mounting.t_b_s,
        t_b_dvl=dvl_spec.mounting.t_b_s,
        noise=NoiseModel.of(imu, dvl_spec.noise_sigma),
        configured=dvl_spec.mounting.R_b_s,
    )
    assert fit is not None
    true = rpy_to_R(*np.deg2rad(sim.info["dvl"]["true_mounting_rpy_deg"]))
    return rotation_error_deg(true, fit.R_b_dvl), fit


def test_the_bluerov2_mounting_is_found_exactly_from_perfect_sensors(
    bluerov2_survey: Simulation,
) -> None:
    """From noise-free IMU and DVL the fit is the true rotation within 0.05 deg (the IMU
    samples held over their steps lagged the rotation by half a step times the change of
    rate, 5 mm/s over a window in the pitching: 0.87 deg; and the outlier test then left
    out 40 % of the samples)."""
    error, fit = _fit_error_deg(bluerov2_survey)
    assert error < 0.05
    dvl = bluerov2_survey.sensor_data.dvl
    assert dvl is not None and fit.samples > 0.95 * np.count_nonzero(dvl.valid)


def test_a_pitched_dvl_on_the_bluerov2_is_found_with_realistic_sensors() -> None:
    """Ten minutes of the BlueROV2's survey with its Pixhawk-class IMU (biases walking by
    several mrad/s and tenths of m/s^2 over the recording, as configured) and a DVL
    pitched 90 deg from the configuration: the fit explains the data (a constant bias
    left 24 mm/s against 10 mm/s of DVL noise and a fit 86 deg off), the configured
    rotation is refuted, the fit is within 3 of its sigmas and the proposal is the true
    rotation."""
    config = load_config(packaged_vehicle_path("bluerov2-heavy"))
    sim = run_scenario(
        "survey",
        seed=3,
        duration_s=600.0,
        config=config,
        quirks=Quirks(dvl_rotation_rpy_deg=(0.0, 90.0, 0.0)),
    )
    error, fit = _fit_error_deg(sim)
    dvl_spec = sim.config.sensors.dvl
    assert dvl_spec is not None
    assert explains_data(fit) and not configured_fits(fit)
    assert error < 3.0 * float(np.max(fit.sigma_deg))
    true = rpy_to_R(*np.deg2rad(sim.info["dvl"]["true_mounting_rpy_deg"]))
    assert rotation_error_deg(true, proposed_rotation(fit, dvl_spec.mounting.R_b_s)) < 0.5
