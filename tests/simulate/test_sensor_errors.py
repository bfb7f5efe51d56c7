"""Realistic sensor errors have their configured sizes (the perfect run has the same instants)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from smoother import quaternions
from smoother.simulate import DvlMessage, Simulation, get_scenario, run_scenario
from smoother.simulate.mission import default_config
from smoother.simulate.sensor_errors import REALISTIC, misalignment_matrix


def _common(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    _, ia, ib = np.intersect1d(a, b, return_indices=True)
    return ia, ib


def test_imu_noise_is_density_times_sqrt_rate(
    perfect_transect: Simulation, realistic_transect: Simulation
) -> None:
    spec = realistic_transect.config.sensors.imu
    gyro = realistic_transect.sensor_data.imu.omega_imu - perfect_transect.sensor_data.imu.omega_imu
    accel = realistic_transect.sensor_data.imu.f_imu - perfect_transect.sensor_data.imu.f_imu
    # first differences remove the slowly walking bias: var(diff) = 2 sigma^2
    gyro_sigma = np.std(np.diff(gyro, axis=0)) / np.sqrt(2.0)
    accel_sigma = np.std(np.diff(accel, axis=0)) / np.sqrt(2.0)
    assert gyro_sigma == pytest.approx(spec.gyro_noise_density * np.sqrt(spec.rate_hz), rel=0.03)
    assert accel_sigma == pytest.approx(spec.accel_noise_density * np.sqrt(spec.rate_hz), rel=0.03)


def test_imu_turn_on_bias_is_the_recorded_one(
    perfect_transect: Simulation, realistic_transect: Simulation
) -> None:
    sim = realistic_transect
    gyro = sim.sensor_data.imu.omega_imu - perfect_transect.sensor_data.imu.omega_imu
    b0 = np.array(sim.info["imu"]["gyro_bias_turn_on_rad_s"])
    n = len(gyro)
    spec = sim.config.sensors.imu
    assert np.abs(b0).max() > 3 * spec.gyro_sigma / np.sqrt(n)  # a bias worth estimating
    assert np.allclose(gyro.mean(axis=0), b0, atol=4 * spec.gyro_sigma / np.sqrt(n))
    assert np.allclose(sim.imu_bias.gyro_bias[0], b0)
    walk = sim.imu_bias.gyro_bias[-1] - b0
    assert np.all(np.abs(walk) < 5 * spec.gyro_bias_random_walk * np.sqrt(60.0))


def test_magnetometer_and_depth_noise(
    perfect_transect: Simulation, realistic_transect: Simulation
) -> None:
    config = realistic_transect.config
    mag = realistic_transect.sensor_data.mag.m_mag - perfect_transect.sensor_data.mag.m_mag  # type: ignore[union-attr]
    assert np.std(mag) == pytest.approx(config.sensors.mag.noise_sigma, rel=0.03)  # type: ignore[union-attr]
    depth = realistic_transect.sensor_data.depth.depth - perfect_transect.sensor_data.depth.depth  # type: ignore[union-attr]
    spec = config.sensors.depth
    assert spec is not None
    assert np.std(depth) == pytest.approx(spec.depth_sigma(config.vehicle.gravity), rel=0.1)


def test_dvl_scale_misalignment_noise_and_outliers_are_as_recorded(
    perfect_transect: Simulation, realistic_transect: Simulation
) -> None:
    real, perfect = realistic_transect.sensor_data.dvl, perfect_transect.sensor_data.dvl
    assert real is not None and perfect is not None
    info = realistic_transect.info["dvl"]
    scale = info["scale_error"]
    low, high = REALISTIC.dvl_scale_error
    assert low <= abs(scale) <= high
    R_mis = misalignment_matrix(np.deg2rad(info["misalignment_rpy_deg"]))
    # the true DVL frame is R_b_s R_mis: y = (1 + s) R_mis^T y_ideal
    ia, ib = _common(real.t_ns, perfect.t_ns)
    expected = (1.0 + scale) * perfect.v_dvl[ib] @ R_mis
    residual = real.v_dvl[ia] - expected
    sigma = realistic_transect.config.sensors.dvl.noise_sigma  # type: ignore[union-attr]
    gross = np.any(np.abs(residual) > 6 * sigma, axis=1)
    assert np.count_nonzero(gross) <= info["pings"]["outlier"]
    assert np.std(residual[~gross]) == pytest.approx(sigma, rel=0.1)
    # the realistic run drops what the perfect one keeps: invalid reports and dropouts
    assert len(real) < len(perfect)
    assert info["pings"]["invalid"] > 0


def test_survey_dvl_faults_have_their_rates(survey_start: Simulation) -> None:
    pings = survey_start.info["dvl"]["pings"]
    assert sum(pings.values()) == pytest.approx(500.0 * 8.0, rel=0.02)
    reported = pings["valid"] + pings["outlier"] + pings["invalid"]
    assert pings["invalid"] / reported == pytest.approx(
        REALISTIC.dvl_invalid_probability, abs=0.015
    )
    assert 0 < pings["outlier"] / reported < 0.01
    assert len(survey_start.info["dvl"]["random_dropouts_s"]) > 3


def test_a50_message_keeps_invalid_reports_flagged() -> None:
    sim = run_scenario("lake-transect", seed=5, duration_s=40.0, dvl_message=DvlMessage.A50)
    dvl = sim.sensor_data.dvl
    assert dvl is not None
    assert sim.config.topics["dvl"].topic == "/dvl/data"
    invalid = ~dvl.valid
    assert 0 < np.count_nonzero(invalid) < 0.2 * len(dvl)
    assert np.all(np.isnan(dvl.altitude[invalid]))
    assert np.all(np.isnan(dvl.beam_ranges[invalid]))
    assert dvl.beam_ranges.shape == (len(dvl), 4)
    valid_ranges = dvl.beam_ranges[~invalid]
    tilt = sim.config.sensors.dvl.beam_tilt  # type: ignore[union-attr]
    slant = np.broadcast_to(dvl.altitude[~invalid, None] / np.cos(tilt), valid_ranges.shape)
    echoes = np.isfinite(valid_ranges)  # weak echoes drop about 1 % of the beams
    assert 0.95 < np.mean(echoes) < 1.0
    # a nearly level vehicle over a gently rolling bed
    assert np.allclose(valid_ranges[echoes], slant[echoes], rtol=0.05)
    assert np.all((dvl.altitude[~invalid] > 3.0) & (dvl.altitude[~invalid] < 7.0))
    assert np.all(np.isnan(dvl.cov_dvl))  # the A50 message has no covariance


def test_mag_calibration_scenario_has_uncalibrated_iron() -> None:
    sim = run_scenario("mag-calibration", seed=2, duration_s=30.0)
    mag, spec = sim.sensor_data.mag, sim.config.sensors.mag
    assert mag is not None and spec is not None
    scenario = get_scenario("mag-calibration")
    assert np.allclose(sim.info["magnetometer"]["hard_iron_T"], scenario.hard_iron)
    R_nb = quaternions.to_rotation_matrices(sim.truth.at(mag.t_ns).q_nb_wxyz)
    ideal = np.einsum("nji,j->ni", R_nb, spec.field_n) @ spec.mounting.R_s_b.T
    expected = ideal @ scenario.soft_iron.T + scenario.hard_iron
    residual = mag.m_mag - expected
    assert np.std(residual) == pytest.approx(spec.noise_sigma, rel=0.05)
    assert np.abs(np.mean(mag.m_mag - ideal, axis=0)).max() > 10 * spec.noise_sigma
    assert np.allclose(spec.hard_iron, 0.0)  # the navigation config does not know the iron


def test_a_config_without_imu_bias_gives_a_bias_free_imu() -> None:
    base = default_config()
    imu = dataclasses.replace(
        base.sensors.imu,
        gyro_bias_sigma=0.0,
        gyro_bias_random_walk=0.0,
        accel_bias_sigma=0.0,
        accel_bias_random_walk=0.0,
    )
    config = dataclasses.replace(base, sensors=dataclasses.replace(base.sensors, imu=imu))
    sim = run_scenario("lake-transect", seed=3, duration_s=10.0, config=config)
    assert np.all(sim.imu_bias.gyro_bias == 0.0) and np.all(sim.imu_bias.accel_bias == 0.0)
    perfect = run_scenario(
        "lake-transect", seed=3, duration_s=10.0, config=config, perfect_sensors=True
    )
    noise = sim.sensor_data.imu.omega_imu - perfect.sensor_data.imu.omega_imu
    assert np.abs(noise.mean(axis=0)).max() < 4 * imu.gyro_sigma / np.sqrt(len(noise))
