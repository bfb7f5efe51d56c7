"""Coarse alignment of the first keyframe from accelerometer, magnetometer, DVL and depth."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from smoother.config import load_config
from smoother.config.model import Config, Mounting
from smoother.config.packaged import packaged_vehicle_path
from smoother.graph.initial import initial_state
from smoother.graph.options import SmootherOptions
from smoother.rotations import R_to_rpy, rpy_to_R
from smoother.sensors import dvl_velocity, magnetometer
from smoother.streams import DepthSamples, DvlSamples, ImuSamples, MagSamples

MS = 1_000_000


@pytest.fixture(scope="module")
def config() -> Config:
    base = load_config(packaged_vehicle_path("falcon"))
    # a tilted IMU and magnetometer mounting exercises the frame changes
    mounting = Mounting(R_b_s=rpy_to_R(0.02, -0.03, 0.5), t_b_s=np.array([0.1, 0.0, -0.1]))
    imu = dataclasses.replace(base.sensors.imu, mounting=mounting)
    assert base.sensors.mag is not None
    mag = dataclasses.replace(base.sensors.mag, mounting=mounting)
    return dataclasses.replace(base, sensors=dataclasses.replace(base.sensors, imu=imu, mag=mag))


def test_attitude_velocity_and_depth_recovered_at_rest_and_moving(config: Config):
    roll, pitch, yaw = 0.05, -0.08, 2.9
    R_nb = rpy_to_R(roll, pitch, yaw)
    R_b_imu = config.sensors.imu.mounting.R_b_s
    g = config.vehicle.gravity
    t = np.arange(0, 1200 * MS, 10 * MS, dtype=np.int64)
    f_b = -R_nb.T @ np.array([0.0, 0.0, g])
    imu = ImuSamples(
        t_ns=t, f_imu=np.tile(R_b_imu.T @ f_b, (len(t), 1)), omega_imu=np.zeros((len(t), 3))
    )
    assert config.sensors.mag is not None and config.sensors.dvl is not None
    mag = MagSamples(t_ns=t, m_mag=np.tile(magnetometer(R_nb, config.sensors.mag), (len(t), 1)))
    v_b = np.array([0.3, -0.05, 0.02])
    dvl = DvlSamples(
        t_ns=np.array([200 * MS]),
        v_dvl=dvl_velocity(v_b, np.zeros(3), config.sensors.dvl.mounting)[None, :],
        cov_dvl=np.full((1, 3, 3), np.nan),
        valid=np.array([True]),
        altitude=np.array([5.0]),
        beam_ranges=np.zeros((1, 0)),
    )
    assert config.sensors.depth is not None
    depth_origin = 3.0
    sensor_depth = depth_origin + (R_nb @ config.sensors.depth.mounting.t_b_s)[2]
    depth = DepthSamples(t_ns=np.array([0, 100 * MS]), depth=np.full(2, sensor_depth))
    state = initial_state(
        0,
        imu,
        mag=mag,
        dvl=dvl,
        dvl_rows=np.array([0]),
        depth=depth,
        config=config,
        options=SmootherOptions(),
    )
    np.testing.assert_allclose(R_to_rpy(state.R_nb), [roll, pitch, yaw], atol=1e-9)
    np.testing.assert_allclose(state.v_n, R_nb @ v_b, atol=1e-12)
    np.testing.assert_allclose(state.p_n, [0.0, 0.0, depth_origin], atol=1e-12)
    assert state.heading_from_mag and state.velocity_from_dvl


def test_without_magnetometer_yaw_is_zero_and_velocity_prior_is_loose(config: Config):
    t = np.arange(0, 500 * MS, 10 * MS, dtype=np.int64)
    f_imu = np.tile(
        config.sensors.imu.mounting.R_b_s.T @ np.array([0.0, 0.0, -config.vehicle.gravity]),
        (len(t), 1),
    )
    imu = ImuSamples(t_ns=t, f_imu=f_imu, omega_imu=np.zeros((len(t), 3)))
    options = SmootherOptions()
    state = initial_state(
        0,
        imu,
        mag=None,
        dvl=None,
        dvl_rows=np.zeros(0, np.int64),
        depth=None,
        config=config,
        options=options,
    )
    np.testing.assert_allclose(state.R_nb, np.eye(3), atol=1e-12)
    assert not state.heading_from_mag and not state.velocity_from_dvl
    assert state.velocity_sigma == options.initial_velocity_sigma
    assert math.isclose(state.p_n[2], 0.0)
