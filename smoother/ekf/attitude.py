"""Quaternion algebra the EKFs need, with analytic Jacobians.

The filters carry ``q_nb_wxyz`` (Hamilton, scalar first, body to NED) as four
state components and keep it unit by normalising after every step. The
measurement and process models use the polynomial rotation

    R(q) = I + 2 w S(u) + 2 S(u)^2,   q = [w, u],

which equals :func:`smoother.rotations.quat_wxyz_to_R` on unit quaternions and
whose derivative is :func:`smoother.rotations.quat_wxyz_to_R_d_q`; the
models' Jacobians (:mod:`smoother.ekf.kernels`) are of this polynomial, so they
can be checked by perturbing the four quaternion components directly.

Attitude errors are reported as a body-frame rotation vector ``dtheta_b``:
``q_true = q_est (x) [1, dtheta_b / 2]``, i.e. ``R_nb_true = R_nb_est Exp(dtheta_b)``
(the right perturbation, as GTSAM's ``Rot3``/``Pose3`` retract). Then
``q_true - q_est = 1/2 W(q) dtheta_b`` with ``W`` from :func:`quat_rate_matrix`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from smoother.ekf import kernels

FloatArray = NDArray[np.float64]


def quat_rate_matrix(q_wxyz: FloatArray) -> FloatArray:
    """``W(q)`` (4, 3) with ``S(omega) q = W(q) omega = q (x) [0, omega]`` (paper eq. 28)."""
    return kernels.quat_rate(np.ascontiguousarray(q_wxyz, dtype=float))


def quat_covariance_from_rotvec(q_wxyz: FloatArray, cov_theta_b: FloatArray) -> FloatArray:
    """Quaternion-component covariance (4, 4, rank 3) of a body rotation-vector covariance."""
    W = quat_rate_matrix(q_wxyz)
    return 0.25 * W @ cov_theta_b @ W.T


def rotvec_error_b(q_est_wxyz: FloatArray, q_true_wxyz: FloatArray) -> FloatArray:
    """``dtheta_b = Log(R_est^T R_true)`` (rad) for (N, 4) or (4,) quaternion arrays."""
    q_est = np.atleast_2d(q_est_wxyz)
    q_true = np.atleast_2d(q_true_wxyz)
    w1, v1 = q_est[:, 0], q_est[:, 1:]
    w2, v2 = q_true[:, 0], q_true[:, 1:]
    # q_err = conj(q_est) (x) q_true
    w = w1 * w2 + np.einsum("ij,ij->i", v1, v2)
    v = w1[:, None] * v2 - w2[:, None] * v1 - np.cross(v1, v2)
    sign = np.where(w < 0.0, -1.0, 1.0)
    w, v = w * sign, v * sign[:, None]
    s = np.linalg.norm(v, axis=1)
    angle = 2.0 * np.arctan2(s, w)
    scale = np.where(s > 1e-12, angle / np.maximum(s, 1e-300), 2.0)
    out = v * scale[:, None]
    return out if np.ndim(q_est_wxyz) == 2 else out[0]
