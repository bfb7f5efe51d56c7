"""Degenerate data: a clear EstimationError or a documented fallback, never a gtsam traceback."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from smoother.config import load_config
from smoother.config.packaged import packaged_vehicle_path
from smoother.errors import EstimationError
from smoother.graph.options import SmootherOptions
from smoother.graph.run import run_isam2
from smoother.sensors import accelerometer, magnetometer
from smoother.simulate import Simulation
from smoother.streams import (
    DepthSamples,
    DvlSamples,
    ImuSamples,
    MagSamples,
    SensorData,
    ThrusterInputs,
)

MS = 1_000_000
FAST = SmootherOptions(compute_marginals=False, causal_covariance=False)


def _horizontal_rms(result, sim: Simulation) -> float:
    truth = sim.truth.at(result.smoothed.t_ns)
    error = result.smoothed.p_n[:, :2] - truth.p_n[:, :2]
    return float(np.sqrt(np.mean(np.sum(error**2, axis=1))))


def test_without_magnetometer_yaw_is_relative_to_the_start(lake_short: Simulation):
    data = dataclasses.replace(lake_short.sensor_data, mag=None)
    result = run_isam2(data, lake_short.config, FAST)
    assert not result.summary["sensors"]["magnetometer"]
    assert any("no heading source" in note for note in result.summary["notes"])
    # the initial heading defines north: the first keyframe's yaw is 0
    q = result.smoothed.q_nb_wxyz[0]
    yaw = np.arctan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2))
    assert abs(yaw) < 0.05


def test_without_thruster_inputs_the_model_is_dropped(lake_short: Simulation):
    data = dataclasses.replace(lake_short.sensor_data, thrusters=None)
    result = run_isam2(data, lake_short.config, FAST)
    assert not result.summary["sensors"]["hydrodynamic_model"]
    assert any("no thruster inputs" in note for note in result.summary["notes"])
    assert _horizontal_rms(result, lake_short) < 0.2


def test_every_dvl_report_invalid_falls_back_to_the_model(lake_short: Simulation):
    dvl = lake_short.sensor_data.dvl
    assert dvl is not None
    invalid = dataclasses.replace(dvl, valid=np.zeros(len(dvl), dtype=bool))
    data = dataclasses.replace(lake_short.sensor_data, dvl=invalid)
    result = run_isam2(data, lake_short.config, FAST)
    assert not result.summary["sensors"]["dvl"]
    assert any("no usable DVL report" in note for note in result.summary["notes"])
    assert any("current is unobservable" in note for note in result.summary["notes"])


def test_no_velocity_source_is_an_estimation_error(lake_short: Simulation):
    data = dataclasses.replace(lake_short.sensor_data, dvl=None, thrusters=None)
    with pytest.raises(EstimationError, match="nothing measures the velocity"):
        run_isam2(data, lake_short.config, FAST)


def test_minutes_long_imu_gap_is_an_estimation_error(lake: Simulation):
    imu = lake.sensor_data.imu
    t_s = (imu.t_ns - imu.t_ns[0]) * 1e-9
    keep = (t_s < 50.0) | (t_s > 170.0)
    gapped = ImuSamples(t_ns=imu.t_ns[keep], f_imu=imu.f_imu[keep], omega_imu=imu.omega_imu[keep])
    data = dataclasses.replace(lake.sensor_data, imu=gapped)
    with pytest.raises(EstimationError, match=r"gap of 120\.0 s at 50\.0 s"):
        run_isam2(data, lake.config, FAST)


def test_thruster_columns_must_match_the_vehicle(lake_short: Simulation):
    thrusters = lake_short.sensor_data.thrusters
    assert thrusters is not None
    wrong = ThrusterInputs(t_ns=thrusters.t_ns, u=thrusters.u[:, :3])
    data = dataclasses.replace(lake_short.sensor_data, thrusters=wrong)
    with pytest.raises(EstimationError, match="3 columns but the vehicle"):
        run_isam2(data, lake_short.config, FAST)


def _stationary(with_dvl: bool) -> SensorData:
    config = load_config(packaged_vehicle_path("falcon"))
    assert config.sensors.mag is not None
    t = np.arange(0, 30_000 * MS, 10 * MS, dtype=np.int64) + 1_700_000_000 * 1_000_000_000
    f = accelerometer(
        np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3), config.sensors.imu.mounting, 9.81
    )
    dvl_t = t[12::12] + 3 * MS
    return SensorData(
        imu=ImuSamples(t, np.tile(f, (len(t), 1)), np.zeros((len(t), 3))),
        mag=MagSamples(t, np.tile(magnetometer(np.eye(3), config.sensors.mag), (len(t), 1))),
        dvl=(
            DvlSamples(
                dvl_t,
                np.zeros((len(dvl_t), 3)),
                np.full((len(dvl_t), 3, 3), np.nan),
                np.ones(len(dvl_t), dtype=bool),
                np.full(len(dvl_t), 5.0),
                np.zeros((len(dvl_t), 0)),
            )
            if with_dvl
            else None
        ),
        depth=DepthSamples(t[::10] + MS, np.full(len(t[::10]), 3.2)),
        thrusters=ThrusterInputs(t[::5] + 2 * MS, np.zeros((len(t[::5]), 5))),
        source="stationary",
    )


@pytest.mark.parametrize("with_dvl", [True, False])
def test_a_vehicle_that_never_moves_stays_put(with_dvl: bool):
    config = load_config(packaged_vehicle_path("falcon"))
    result = run_isam2(_stationary(with_dvl), config)
    smoothed = result.smoothed
    assert np.abs(smoothed.p_n[:, :2]).max() < 0.05
    assert np.abs(smoothed.v_n).max() < 0.01
    assert np.all(np.isfinite(smoothed.cov_p_n))
    assert result.summary["distance_travelled_m"] < 0.1
