"""The AHRS in the smoother: reports predicted to the keyframes, an absolute heading without
a magnetometer, the heading bias against a magnetometer, and the heading source chosen."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from smoother.config.model import AhrsFactor, HeadingSource
from smoother.graph.ahrs import keyframe_attitudes
from smoother.graph.measurements import HeldSignal
from smoother.graph.options import SmootherOptions
from smoother.graph.run import run_isam2
from smoother.quaternions import multiply, to_rotation_matrices, yaw
from smoother.rotations import R_to_quat_wxyz, rpy_to_R, so3_exp
from smoother.simulate import Simulation, run_scenario
from smoother.simulate.recording_options import AhrsErrors, HeadingTopics, Recording
from smoother.streams import AttitudeSamples


@pytest.fixture(scope="module")
def lake_both() -> Simulation:
    """90 s of the lake transect with a magnetometer and an AHRS 3 deg off in heading."""
    recording = Recording(heading=HeadingTopics.BOTH, ahrs=AhrsErrors(heading_bias_deg=3.0))
    return run_scenario("lake-transect", seed=4, duration_s=90.0, recording=recording)


def _yaw_errors_deg(sim: Simulation, t_ns: np.ndarray, q_nb: np.ndarray) -> np.ndarray:
    truth = sim.truth.at(t_ns)
    difference = yaw(q_nb) - yaw(truth.q_nb_wxyz)
    errors: np.ndarray = np.degrees(np.angle(np.exp(1j * difference)))
    return errors


def test_reports_are_predicted_to_the_keyframe_through_the_gyro() -> None:
    """A body turning at a constant rate, the sensor mounted yawed: the attitude at each
    keyframe from reports around it equals the truth there."""
    rate = np.array([0.05, -0.02, 0.3])  # rad/s, body
    R_b_s = rpy_to_R(0.1, 0.0, math.radians(90.0))
    t = np.arange(0, 3_000_000_000, 10_000_000, dtype=np.int64)
    q_nb = np.array([R_to_quat_wxyz(so3_exp(rate * s)) for s in t * 1e-9])
    q_ns = multiply(q_nb, R_to_quat_wxyz(R_b_s))
    gyro = HeldSignal(t, np.tile(rate, (t.shape[0], 1)))
    keyframes = np.array([500_000_000, 1_250_000_000, 2_000_000_000], dtype=np.int64)
    ahrs = AttitudeSamples(t_ns=t, q_ns_wxyz=q_ns, sigma_rad=np.full((t.shape[0], 3), np.nan))
    q, sigma, count = keyframe_attitudes(
        keyframes, ahrs, R_b_s=R_b_s, R_b_imu=np.eye(3), gyro=gyro, window_s=0.2
    )
    assert count.tolist() == [21, 21, 21] and np.all(np.isnan(sigma))
    for k, t_k in enumerate(keyframes):
        expected = so3_exp(rate * t_k * 1e-9) @ R_b_s
        np.testing.assert_allclose(to_rotation_matrices(q[k : k + 1])[0], expected, atol=1e-9)


@pytest.mark.parametrize("factor", list(AhrsFactor))
def test_without_a_magnetometer_the_ahrs_gives_the_absolute_heading(
    lake_both: Simulation, factor: AhrsFactor
) -> None:
    """The AHRS (magnetic north turned by the configured declination) without its bias: the
    smoother's yaw is absolute, within a tenth of a degree RMS."""
    sim = run_scenario(
        "lake-transect",
        seed=4,
        duration_s=90.0,
        recording=Recording(heading=HeadingTopics.AHRS),
    )
    assert sim.sensor_data.mag is None
    config = sim.config
    assert config.sensors.ahrs is not None
    config = dataclasses.replace(
        config,
        sensors=dataclasses.replace(
            config.sensors, ahrs=dataclasses.replace(config.sensors.ahrs, factor=factor)
        ),
    )
    result = run_isam2(sim.sensor_data, config, SmootherOptions(compute_marginals=False))
    assert result.summary["heading_source"] == "ahrs"
    errors = _yaw_errors_deg(sim, result.smoothed.t_ns, result.smoothed.q_nb_wxyz)
    assert np.sqrt(np.mean(errors**2)) < 0.1
    assert "ahrs" in result.smoothed.innovations


def test_the_heading_bias_is_estimated_against_the_magnetometer(lake_both: Simulation) -> None:
    sim = lake_both
    spec = sim.config.sensors.ahrs
    assert spec is not None
    config = dataclasses.replace(
        sim.config,
        sensors=dataclasses.replace(
            sim.config.sensors, ahrs=dataclasses.replace(spec, heading_bias=True)
        ),
    )
    result = run_isam2(sim.sensor_data, config, SmootherOptions(compute_marginals=False))
    assert result.summary["heading_source"] == "magnetometer+ahrs"
    assert result.calibration["ahrs_heading_bias"]["value_deg"] == pytest.approx(3.0, abs=0.3)
    without_bias = run_isam2(
        sim.sensor_data, sim.config, SmootherOptions(use_mag=False, compute_marginals=False)
    )
    errors = _yaw_errors_deg(sim, without_bias.smoothed.t_ns, without_bias.smoothed.q_nb_wxyz)
    assert np.mean(errors) == pytest.approx(3.0, abs=0.3)  # an AHRS alone carries its bias


def test_heading_source_none_ignores_both(lake_both: Simulation) -> None:
    sim = lake_both
    config = dataclasses.replace(
        sim.config,
        sensors=dataclasses.replace(sim.config.sensors, heading_source=HeadingSource.NONE),
    )
    result = run_isam2(sim.sensor_data, config, SmootherOptions(compute_marginals=False))
    assert result.summary["heading_source"] == "none"
    assert "mag" not in result.smoothed.innovations and "ahrs" not in result.smoothed.innovations
