"""The gyro against the AHRS's own rotation: one scale, from the heading changes.

Over windows of :data:`WINDOW_S` the AHRS's heading changes by ``dpsi_ahrs``
(wrapped to ``[-pi, pi)``, of its sensor frame turned into the body with its
mounting; for a full attitude the same heading). The gyro predicts
``dpsi_gyro = int e_z^T R_nb omega_b dt`` (NED down component of the body rate,
with the estimate's attitude, which turns the gyro's axes, not its scale). The
least-squares scale ``k = sum(dpsi_ahrs dpsi_gyro) / sum(dpsi_gyro^2)`` is 1 for
consistent sensors: ``1/57.3`` for a gyro in deg/s read as rad/s, -1 for opposite
yaw conventions of the IMU and the AHRS topic. It is judged only when the gyro's
heading turns by :data:`MIN_TURN_RAD` in all.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import Config
from smoother.heading_source import ahrs_spec_of
from smoother.quaternions import to_rotation_matrices
from smoother.streams import SensorData

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

WINDOW_S = 2.0
MIN_TURN_RAD = math.radians(90.0)


def gyro_ahrs_scale(
    data: SensorData, config: Config, t_ns: Int64Array, q_nb_wxyz: FloatArray
) -> tuple[float | None, float]:
    """``(k, turned)``: the scale (module docstring; ``None`` without enough turning) and
    the gyro's total heading change (rad), for an estimate at ``t_ns`` with ``q_nb_wxyz``."""
    ahrs, imu = data.ahrs, data.imu
    if ahrs is None or len(ahrs) < 10 or len(imu) < 10 or t_ns.shape[0] < 2:
        return None, 0.0
    inside = (ahrs.t_ns >= imu.t_ns[0]) & (ahrs.t_ns <= imu.t_ns[-1])
    if np.count_nonzero(inside) < 10:
        return None, 0.0
    R_b_s = ahrs_spec_of(config).mounting.R_b_s
    R_nb_ahrs = to_rotation_matrices(ahrs.q_ns_wxyz[inside]) @ R_b_s.T
    t_ahrs = ahrs.t_ns[inside]
    psi = np.arctan2(R_nb_ahrs[:, 1, 0], R_nb_ahrs[:, 0, 0])
    nearest = np.clip(np.searchsorted(t_ns, imu.t_ns), 0, t_ns.shape[0] - 1)
    R_nb = to_rotation_matrices(q_nb_wxyz)[nearest]
    omega_b = imu.omega_imu @ config.sensors.imu.mounting.R_b_s.T
    yaw_rate = np.einsum("nj,nj->n", R_nb[:, 2, :], omega_b)
    dt = np.diff(imu.t_ns) * 1e-9
    turned_at = np.concatenate([[0.0], np.cumsum(0.5 * (yaw_rate[1:] + yaw_rate[:-1]) * dt)])
    period_s = float(np.median(np.diff(t_ahrs))) * 1e-9
    step = max(1, round(WINDOW_S / period_s)) if period_s > 0 else 1
    at = np.arange(0, t_ahrs.shape[0], step)
    x = (t_ahrs[at] - imu.t_ns[0]).astype(np.float64)
    gyro = np.diff(np.interp(x, (imu.t_ns - imu.t_ns[0]).astype(np.float64), turned_at))
    observed = np.mod(np.diff(psi[at]) + math.pi, 2.0 * math.pi) - math.pi
    turned = float(np.sum(np.abs(gyro)))
    if turned < MIN_TURN_RAD or gyro.shape[0] == 0:
        return None, turned
    return float(np.sum(observed * gyro) / np.sum(gyro * gyro)), turned
