"""The initial state of both EKFs, from the first seconds of data (coarse alignment).

At the start time ``t0`` (the first IMU sample the filter uses):

- roll and pitch from the mean specific force over ``alignment_window_s``
  (the vehicle is assumed not to accelerate: ``f_b = -R_bn g_n``), so
  ``z_b = R_bn e_3 = -f_b / |f_b|``, ``roll = atan2(z_y, z_z)``, ``pitch = -asin(z_x)``;
- yaw from the mean calibrated magnetometer field levelled with that roll and
  pitch, measured against the horizontal direction of the configured field
  ``m_n`` (so the field's declination is accounted for); without a magnetometer the
  heading of the first AHRS report (``use_ahrs``), else 0;
- ``omega_b`` from the mean gyro, ``a_b = 0``;
- ``v_b`` from the first valid DVL report within the window (eq. 35 inverted:
  ``v_b = R_b_dvl y - omega_b x t_b_dvl``) when the DVL is fused, else zero;
- ``p_n = [0, 0, z]``: the horizontal origin is the start; ``z`` puts the
  pressure sensor at its first measured depth (0 without a depth sensor).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import Config
from smoother.ekf.layout import StateLayout
from smoother.ekf.measurements import MagnetometerModel
from smoother.ekf.tuning import EkfTuning, initial_covariance
from smoother.errors import EstimationError
from smoother.heading_source import ahrs_spec_of
from smoother.quaternions import to_rotation_matrices
from smoother.rotations import R_to_quat_wxyz, rpy_to_R
from smoother.streams import SensorData

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class FilterState:
    """The filter at one time: stamp (ns), state, covariance, held input ``tau_b`` (or None),
    and per sensor the stamp of its last fused measurement (for the gate's recovery)."""

    t_ns: int
    x: FloatArray
    P: FloatArray
    tau_b: FloatArray | None = None
    last_fused_ns: tuple[tuple[str, int], ...] = ()


def align(
    data: SensorData,
    config: Config,
    layout: StateLayout,
    tuning: EkfTuning,
    *,
    t0_ns: int,
    use_dvl: bool,
    use_mag: bool,
    use_ahrs: bool = False,
) -> FilterState:
    """Initial state and covariance at ``t0_ns`` (see the module docstring)."""
    window_ns = round(tuning.alignment_window_s * 1e9)
    imu = data.imu
    in_window = (imu.t_ns >= t0_ns) & (imu.t_ns <= t0_ns + window_ns)
    if not np.any(in_window):
        raise EstimationError(
            f"{data.source}: no IMU sample in the first {tuning.alignment_window_s} s "
            "after the start: cannot find the initial attitude"
        )
    imu_spec = config.sensors.imu
    R_b_imu = imu_spec.mounting.R_b_s
    f_b = R_b_imu @ imu.f_imu[in_window].mean(axis=0)
    omega_b = R_b_imu @ imu.omega_imu[in_window].mean(axis=0)
    norm_f = float(np.linalg.norm(f_b))
    if norm_f < 0.5 * config.vehicle.gravity:
        raise EstimationError(
            f"{data.source}: mean specific force {norm_f:.2f} m/s^2 at the start is far from "
            "gravity: check the IMU units and topic"
        )
    z_b = -f_b / norm_f
    roll = float(np.arctan2(z_b[1], z_b[2]))
    pitch = float(-np.arcsin(np.clip(z_b[0], -1.0, 1.0)))
    yaw = 0.0
    mag_spec = config.sensors.mag
    if use_mag and mag_spec is not None and data.mag is not None:
        mag = data.mag
        mag_window = (mag.t_ns >= t0_ns) & (mag.t_ns <= t0_ns + window_ns)
        if np.any(mag_window):
            m_unit = MagnetometerModel(layout, mag_spec).prepare(mag.m_mag[mag_window])
            m_b = mag_spec.mounting.R_b_s @ m_unit.mean(axis=0)
            levelled = rpy_to_R(roll, pitch, 0.0) @ m_b  # = Rz(yaw)^T m_n
            field_n = np.asarray(mag_spec.field_n, dtype=float)
            yaw = float(np.arctan2(field_n[1], field_n[0]) - np.arctan2(levelled[1], levelled[0]))
            use_ahrs = False
    if use_ahrs and data.ahrs is not None:
        reports = np.flatnonzero(data.ahrs.t_ns >= t0_ns)
        if reports.size:
            R_ns = to_rotation_matrices(data.ahrs.q_ns_wxyz[reports[:1]])[0]
            R_from_ahrs = R_ns @ ahrs_spec_of(config).mounting.R_b_s.T
            yaw = float(np.arctan2(R_from_ahrs[1, 0], R_from_ahrs[0, 0]))
    R_nb = rpy_to_R(roll, pitch, yaw)
    q = R_to_quat_wxyz(R_nb)

    x = np.zeros(layout.n)
    x[layout.q] = q
    x[layout.omega] = omega_b
    velocity_sigma = tuning.initial_velocity_sigma
    dvl_spec = config.sensors.dvl
    if use_dvl and dvl_spec is not None and data.dvl is not None:
        dvl = data.dvl
        usable = dvl.valid & (dvl.t_ns >= t0_ns) & (dvl.t_ns <= t0_ns + window_ns)
        if np.any(usable):
            k = int(np.flatnonzero(usable)[0])
            t_b_dvl = np.asarray(dvl_spec.mounting.t_b_s, dtype=float)
            x[layout.v] = dvl_spec.mounting.R_b_s @ dvl.v_dvl[k] - np.cross(omega_b, t_b_dvl)
            velocity_sigma = dvl_spec.noise_sigma
    depth_sigma = tuning.initial_position_sigma
    depth_spec = config.sensors.depth
    if depth_spec is not None and data.depth is not None and len(data.depth) > 0:
        k = int(np.searchsorted(data.depth.t_ns, t0_ns))
        k = min(k, len(data.depth) - 1)
        sensor_offset_z = float((R_nb @ np.asarray(depth_spec.mounting.t_b_s, dtype=float))[2])
        x[layout.p.start + 2] = float(data.depth.depth[k]) - sensor_offset_z
        depth_sigma = depth_spec.depth_sigma(config.vehicle.gravity)
    P = initial_covariance(
        layout, q, config, tuning, velocity_sigma=velocity_sigma, depth_sigma=depth_sigma
    )
    return FilterState(t_ns=t0_ns, x=x, P=P)
