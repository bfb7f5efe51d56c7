"""A vehicle holding still: noisy sensor data from the sensor models, for fast tests."""

from __future__ import annotations

import numpy as np

from smoother import sensors
from smoother.config.model import Config
from smoother.rotations import rpy_to_R
from smoother.streams import (
    DepthSamples,
    DvlSamples,
    ImuSamples,
    MagSamples,
    SensorData,
    ThrusterInputs,
)

EPOCH_NS = 1_700_000_000_000_000_000
START_DEPTH_M = 3.0
ATTITUDE_RPY = (0.0, 0.0, 0.7)  # level: a neutral vehicle with its CB above the CG rests level


def static_mission(
    config: Config,
    *,
    duration_s: float = 20.0,
    seed: int = 0,
    dvl_valid: np.ndarray | None = None,
    thruster_inputs: np.ndarray | None = None,
) -> SensorData:
    """IMU and magnetometer at 100 Hz (same stamps), DVL at 8 Hz, depth at 10 Hz,
    thruster inputs at 20 Hz (zero unless given), for a vehicle at rest at
    ``[0, 0, START_DEPTH_M]`` with attitude :data:`ATTITUDE_RPY`."""
    rng = np.random.default_rng(seed)
    s = config.sensors
    g = config.vehicle.gravity
    R_nb = rpy_to_R(*ATTITUDE_RPY)
    t_imu = EPOCH_NS + np.arange(0, round(duration_s * 100)) * 10_000_000
    n = t_imu.shape[0]
    zero = np.zeros(3)
    f = sensors.accelerometer(R_nb, zero, zero, zero, s.imu.mounting, g)
    imu = ImuSamples(
        t_ns=t_imu,
        f_imu=f + s.imu.accel_sigma * rng.standard_normal((n, 3)),
        omega_imu=s.imu.gyro_sigma * rng.standard_normal((n, 3)),
    )
    assert s.mag is not None and s.dvl is not None and s.depth is not None
    m = sensors.magnetometer(R_nb, s.mag)
    mag = MagSamples(t_ns=t_imu, m_mag=m + s.mag.noise_sigma * rng.standard_normal((n, 3)))
    t_dvl = t_imu[::12] + 3_000_000
    nd = t_dvl.shape[0]
    dvl = DvlSamples(
        t_ns=t_dvl,
        v_dvl=s.dvl.noise_sigma * rng.standard_normal((nd, 3)),
        cov_dvl=np.full((nd, 3, 3), np.nan),
        valid=np.ones(nd, dtype=bool) if dvl_valid is None else dvl_valid[:nd],
        altitude=np.full(nd, 5.0),
        beam_ranges=np.zeros((nd, 0)),
    )
    t_depth = t_imu[::10] + 1_000_000
    p_sensor = np.array([0.0, 0.0, START_DEPTH_M]) + R_nb @ s.depth.mounting.t_b_s
    depth = DepthSamples(
        t_ns=t_depth,
        depth=p_sensor[2] + s.depth.depth_sigma(g) * rng.standard_normal(t_depth.shape[0]),
    )
    t_thr = t_imu[::5] + 500_000
    n_thr = len(config.vehicle.thrusters)
    u = np.zeros((t_thr.shape[0], n_thr)) if thruster_inputs is None else thruster_inputs
    return SensorData(
        imu=imu,
        mag=mag,
        dvl=dvl,
        depth=depth,
        thrusters=ThrusterInputs(t_ns=t_thr, u=u),
        source="static test mission",
    )
