"""The DVL mounting fit: its solver against a dense one, and the fit on a vehicle that
pitches (the BlueROV2 Heavy's survey)."""

from __future__ import annotations

import numpy as np
import pytest

from smoother.bag.dvl_mounting import (
    DepthInput,
    HeldRotation,
    MountingFit,
    NoiseModel,
    _arrow_solve,
    _depth_rates,
    _Pairs,
    _Rows,
    configured_fits,
    explains_data,
    fit_dvl_mounting,
    proposed_rotation,
    right_angle_candidates,
    rotation_error_deg,
)
from smoother.config.loader import load_config
from smoother.config.packaged import packaged_vehicle_path
from smoother.rotations import rpy_to_R, so3_log
from smoother.simulate.mission import Simulation, run_scenario
from smoother.simulate.options import Quirks
from smoother.streams import DepthSamples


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


def test_the_depth_rate_of_a_row_is_the_slope_of_the_depth_over_its_span() -> None:
    """Rows of 10 DVL samples at 10 Hz over depth samples at 10 Hz descending at 0.2 m/s:
    the rate is exact, its weight the inverse of the sigma of a 10-sample slope and of the
    DVL's mean; a row over a gap in the depth has no weight."""
    dvl_t = np.arange(40, dtype=np.int64) * 100_000_000 + 30_000_000
    pairs = _Pairs(
        window=np.zeros(40, dtype=np.int64),
        sample=np.arange(40, dtype=np.int64),
        local=np.zeros(40, dtype=np.int64),
        partial_s=np.zeros(40),
        tau_s=(dvl_t - dvl_t[0]) * 1e-9,
    )
    rows = _Rows.of(pairs, 1.0)
    depth_t = np.arange(45, dtype=np.int64) * 100_000_000
    keep = (depth_t < 2_000_000_000) | (depth_t > 2_900_000_000)
    depth_t = depth_t[keep]
    samples = DepthSamples(
        t_ns=depth_t, depth=np.asarray(5.0 + 0.2 * depth_t * 1e-9, dtype=np.float64)
    )
    rates = _depth_rates(DepthInput(samples, np.zeros(3), 0.005), rows, dvl_t, 0.01, np.zeros(3))
    assert rates.rate[:2] == pytest.approx([0.2, 0.2])
    t = depth_t[(depth_t >= dvl_t[0] - 50_000_000) & (depth_t <= dvl_t[9] + 50_000_000)] * 1e-9
    sigma = np.sqrt(0.005**2 / np.sum((t - t.mean()) ** 2) + 0.01**2 / 10)
    assert rates.weight[0] == pytest.approx(1.0 / sigma)
    assert rates.weight[2] == 0.0 and rates.weight[3] > 0.0


def test_the_depth_rate_pins_the_pitch_of_the_dvl() -> None:
    """Five minutes of the Falcon's survey with realistic sensors and a DVL yawed 45 deg
    from its configuration: at steady speed a pitch of the DVL reads forward speed as
    heave, which the windows' equations take for a tilt of gravity (pitch off by 3.5 deg,
    sigma 2.8) and the pressure sensor's depth rate does not: within 0.1 deg."""
    sim = run_scenario(
        "survey", seed=2, duration_s=300.0, quirks=Quirks(dvl_rotation_rpy_deg=(0.0, 0.0, 45.0))
    )
    config = sim.config
    imu, dvl_spec, depth_spec = config.sensors.imu, config.sensors.dvl, config.sensors.depth
    assert dvl_spec is not None and depth_spec is not None
    assert sim.sensor_data.dvl is not None and sim.sensor_data.depth is not None
    fit = fit_dvl_mounting(
        sim.sensor_data.imu,
        sim.sensor_data.dvl,
        R_b_imu=imu.mounting.R_b_s,
        t_b_imu=imu.mounting.t_b_s,
        t_b_dvl=dvl_spec.mounting.t_b_s,
        noise=NoiseModel.of(imu, dvl_spec.noise_sigma),
        depth=DepthInput(
            sim.sensor_data.depth,
            depth_spec.mounting.t_b_s,
            depth_spec.depth_sigma(config.vehicle.gravity),
        ),
    )
    assert fit is not None
    true = rpy_to_R(*np.deg2rad(sim.info["dvl"]["true_mounting_rpy_deg"]))
    body_error_deg = np.rad2deg(true @ so3_log(true.T @ fit.R_b_dvl))
    assert abs(body_error_deg[1]) < 0.1 and fit.sigma_deg[1] < 0.1


def test_a_right_angle_outside_the_snap_tolerance_is_proposed_unless_the_data_refute_it() -> None:
    """A fit 4.1 deg from the configured mounting rolled by 180 deg, with sigmas of 1 deg
    (snap tolerance 3.2 deg): that right angle is proposed when its likelihood-ratio test
    (the biases fitted again with it held) leaves it within the refuted excess, else the
    fitted angles."""
    R_configured = rpy_to_R(0.0, 0.0, np.radians(45.0))
    right_angle = rpy_to_R(np.pi, 0.0, np.radians(45.0))
    R_fit = rpy_to_R(*np.radians([-177.4, -2.5, 43.0]))
    assert np.allclose(right_angle_candidates(R_fit, R_configured)[0], right_angle)

    def fit(excess: float | None) -> MountingFit:
        held = () if excess is None else (HeldRotation(right_angle, excess),)
        return MountingFit(
            R_b_dvl=R_fit,
            sigma_deg=np.array([1.0, 0.12, 1.05]),
            residual_m_s=0.0067,
            expected_m_s=0.007,
            windows=43,
            samples=1700,
            gyro_bias=np.zeros(3),
            accel_bias=np.zeros(3),
            right_angles=held,
        )

    assert np.allclose(proposed_rotation(fit(8.2), R_configured), right_angle)
    assert np.allclose(proposed_rotation(fit(16.4), R_configured), R_fit)
    assert np.allclose(proposed_rotation(fit(None), R_configured), R_fit)
