"""DVL bottom-track velocity factor (paper eq. 35, with gyro bias and scale).

Measurement model, in the DVL frame (m/s)::

    h(X, v_n, b) = (1 + s) B^T R_dvl_b (R_nb^T v_n + omega_b x t_b_dvl)
    omega_b      = R_b_imu (omega_imu - b_g)

``v_n`` is the NED ground velocity of the body origin, ``t_b_dvl`` the DVL
position in the body (m), ``omega_imu`` the gyro measurement (IMU frame, rad/s)
nearest the DVL ping, ``b_g`` the gyro part of the IMU bias (IMU frame, so it is
rotated into the body with ``R_b_imu``), ``s`` the optional DVL scale-factor
variable (sound-speed error, dimensionless), and ``B`` the optional boresight
``Rot3`` (identity without it): the DVL's real frame is the configured one rotated by
``B`` (``R_b_dvl' = R_b_dvl B``), so a small mounting error is estimated.
Error ``e = h - y_dvl``.

Jacobians (retraction ``R_nb Exp(dtheta)``, ``p_n + R_nb dp``; ``v_b = R_nb^T v_n``)::

    D_h0_dtheta = [v_b]x          D_h0_dp = 0        D_h0_dv_n = R_nb^T
    D_h0_db_g   = [t_b_dvl]x R_b_imu                 D_h0_db_a = 0
    u = B^T R_dvl_b h0            h = (1 + s) u
    D_h_d(.) = (1 + s) B^T R_dvl_b D_h0_d(.)          D_h_ds = u
    D_h_dbeta = (1 + s) [u]x      (retraction B Exp(beta): (B Exp(beta))^T w = Exp(-beta) B^T w)

A CustomFactor: no built-in GTSAM factor measures a body-frame velocity with a
lever arm driven by the bias-corrected gyro (``GPSFactorArm``/``DopplerFactorArm``
are position / range-rate factors).
"""

from __future__ import annotations

import gtsam
import numpy as np

from factors._linalg import FloatArray, as_rotation, as_vector, cross, positive, skew
from factors.keys import KeyframeKeys
from factors.noise import RobustSpec, diagonal_noise


def dvl_factor(
    keys: KeyframeKeys,
    velocity_dvl: FloatArray,
    omega_imu: FloatArray,
    *,
    R_b_dvl: FloatArray,
    t_b_dvl: FloatArray,
    R_b_imu: FloatArray,
    sigma: float,
    robust: RobustSpec | None = None,
    scale_key: int | None = None,
    boresight_key: int | None = None,
) -> gtsam.CustomFactor:
    """DVL velocity factor on ``keys.pose``, ``keys.velocity``, ``keys.bias`` (+ ``scale_key``,
    + ``boresight_key``).

    ``velocity_dvl``: measured velocity in the DVL frame (m/s); ``omega_imu``:
    raw gyro sample in the IMU frame (rad/s) at the ping time; ``sigma``: per-axis
    velocity sigma (m/s); ``scale_key``: optional ``Vector1`` scale ``s``;
    ``boresight_key``: optional ``Rot3`` boresight ``B``.
    """
    measured = as_vector(velocity_dvl, 3, "velocity_dvl")
    gyro = as_vector(omega_imu, 3, "omega_imu")
    R_dvl_b = as_rotation(R_b_dvl, "R_b_dvl").T
    rotation_b_imu = as_rotation(R_b_imu, "R_b_imu")
    lever_b = as_vector(t_b_dvl, 3, "t_b_dvl")
    D_h0_dbg = skew(lever_b) @ rotation_b_imu
    noise = diagonal_noise(np.full(3, positive(sigma, "DVL sigma")), robust)
    keys_list = [keys.pose, keys.velocity, keys.bias]
    if scale_key is not None:
        keys_list.append(scale_key)
    if boresight_key is not None:
        keys_list.append(boresight_key)
    boresight_slot = len(keys_list) - 1
    pose_key, velocity_key, bias_key = keys.pose, keys.velocity, keys.bias

    def error(
        _: gtsam.CustomFactor, values: gtsam.Values, H: gtsam.JacobianVector | None
    ) -> FloatArray:
        R_nb = values.atPose3(pose_key).rotation().matrix()
        v_n = values.atPoint3(velocity_key)
        b_g = values.atConstantBias(bias_key).gyroscope()
        v_b = R_nb.T @ v_n
        h0 = v_b + cross(rotation_b_imu @ (gyro - b_g), lever_b)
        R_meas_b = R_dvl_b
        if boresight_key is not None:
            R_meas_b = values.atRot3(boresight_key).matrix().T @ R_dvl_b
        h_unscaled = R_meas_b @ h0
        gain = 1.0 + float(values.atVector(scale_key)[0]) if scale_key is not None else 1.0
        if H is not None:
            R_g = gain * R_meas_b
            H[0] = np.hstack([R_g @ skew(v_b), np.zeros((3, 3))])
            H[1] = R_g @ R_nb.T
            H[2] = np.hstack([np.zeros((3, 3)), R_g @ D_h0_dbg])
            if scale_key is not None:
                H[3] = h_unscaled.reshape(3, 1)
            if boresight_key is not None:
                H[boresight_slot] = gain * skew(h_unscaled)
        return gain * h_unscaled - measured

    return gtsam.CustomFactor(noise, keys_list, error)
