"""AHRS factors on a keyframe's attitude: the heading alone, or the whole attitude.

An attitude and heading reference (an IMU's own attitude filter, a DVL's, a compass)
reports the orientation ``R_ns`` of its sensor frame ``s`` in NED; ``R_b_s`` is its
mounting. An optional mission-wide heading bias ``b`` (rad, ``Vector1``, the key
:data:`factors.keys.AHRS_HEADING_BIAS_KEY`) says how far the source's heading runs
ahead of the truth: ``R_ns = Rz(b) R_nb R_b_s``.

Heading factor (:func:`ahrs_heading_factor`), rad::

    M = R_nb R_b_s,   yaw(M) = atan2(M_10, M_00)
    e = wrap(yaw(M) + b - yaw_measured)

with the retraction ``R_nb Exp(dtheta)``: ``M Exp(R_b_s^T dtheta)``, and for ``M Exp(eps)``
``d yaw / d eps = [0, M_10 M_02 - M_00 M_12, M_00 M_11 - M_10 M_01] / (M_00^2 + M_10^2)``,
so ``D_e_dtheta = (d yaw / d eps) R_b_s^T``, ``D_e_dp = 0``, ``D_e_db = 1``.

Attitude factor (:func:`ahrs_attitude_factor`), rad, in NED axes (about north, east,
down: roll-, pitch- and yaw-like)::

    E = Rz(b) R_nb R_b_s R_ns^T,   e = Log(E)

``Rz(b) R_nb Exp(dtheta) = Exp(Rz(b) R_nb dtheta) Rz(b) R_nb`` gives
``D_e_dtheta = J_l^-1(e) Rz(b) R_nb`` and ``D_e_db = J_l^-1(e) e_z``, with ``J_l^-1`` the
inverse left Jacobian of SO(3). Sigmas per NED axis (roll/pitch, roll/pitch, heading).

CustomFactors: GTSAM's ``Pose3AttitudeFactor`` constrains a direction (two axes), not
the heading, and has no bias.
"""

from __future__ import annotations

import math

import gtsam
import numpy as np

from factors._linalg import FloatArray, as_rotation, as_vector, positive, skew
from factors.heading import wrap_angle
from factors.noise import RobustSpec, diagonal_noise

_E_Z = np.array([0.0, 0.0, 1.0])


def yaw_of(R: FloatArray) -> float:
    """ZYX yaw (rad) of a rotation matrix: ``atan2(R_10, R_00)``."""
    return math.atan2(R[1, 0], R[0, 0])


def _yaw_gradient(M: FloatArray) -> FloatArray:
    """``d yaw(M Exp(eps)) / d eps`` at ``eps = 0`` (module docstring)."""
    h = float(M[0, 0] ** 2 + M[1, 0] ** 2)
    gradient: FloatArray = (
        np.array(
            [0.0, M[1, 0] * M[0, 2] - M[0, 0] * M[1, 2], M[0, 0] * M[1, 1] - M[1, 0] * M[0, 1]]
        )
        / h
    )
    return gradient


def _rz(angle: float) -> FloatArray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def so3_left_jacobian_inverse(phi: FloatArray) -> FloatArray:
    """``J_l^-1(phi)``: ``Log(Exp(d) Exp(phi)) = phi + J_l^-1(phi) d`` to first order."""
    theta = float(np.linalg.norm(phi))
    K = skew(phi)
    if theta < 1e-6:
        return np.eye(3) - 0.5 * K + K @ K / 12.0
    coefficient = 1.0 / theta**2 - (1.0 + math.cos(theta)) / (2.0 * theta * math.sin(theta))
    return np.eye(3) - 0.5 * K + coefficient * (K @ K)


def ahrs_heading_factor(
    pose_key: int,
    yaw_measured: float,
    *,
    R_b_s: FloatArray,
    sigma: float,
    bias_key: int | None = None,
    robust: RobustSpec | None = None,
) -> gtsam.CustomFactor:
    """The AHRS's heading (rad, of its sensor frame ``R_b_s``) on ``pose_key``.

    ``bias_key``: the ``Vector1`` heading bias (module docstring), or none.
    """
    R_b_s = as_rotation(R_b_s, "R_b_s")
    measured = float(yaw_measured)
    if not math.isfinite(measured):
        raise ValueError(f"yaw_measured must be finite, got {yaw_measured}")
    noise = diagonal_noise(np.array([positive(sigma, "AHRS heading sigma")]), robust)
    keys = [pose_key] if bias_key is None else [pose_key, bias_key]

    def error(
        _: gtsam.CustomFactor, values: gtsam.Values, H: gtsam.JacobianVector | None
    ) -> FloatArray:
        M = values.atPose3(pose_key).rotation().matrix() @ R_b_s
        bias = 0.0 if bias_key is None else float(values.atVector(bias_key)[0])
        if H is not None:
            H[0] = np.hstack([_yaw_gradient(M) @ R_b_s.T, np.zeros(3)]).reshape(1, 6)
            if bias_key is not None:
                H[1] = np.ones((1, 1))
        return np.array([wrap_angle(yaw_of(M) + bias - measured)])

    return gtsam.CustomFactor(noise, keys, error)


def ahrs_attitude_factor(
    pose_key: int,
    R_ns_measured: FloatArray,
    *,
    R_b_s: FloatArray,
    sigmas: FloatArray,
    bias_key: int | None = None,
    robust: RobustSpec | None = None,
) -> gtsam.CustomFactor:
    """The AHRS's whole attitude ``R_ns_measured`` on ``pose_key``, error in NED axes.

    ``sigmas`` (3,) rad about north, east, down; ``bias_key`` as for the heading factor.
    """
    R_b_s = as_rotation(R_b_s, "R_b_s")
    R_sn = as_rotation(R_ns_measured, "R_ns_measured").T
    noise = diagonal_noise(as_vector(sigmas, 3, "AHRS attitude sigmas"), robust)
    keys = [pose_key] if bias_key is None else [pose_key, bias_key]

    def error(
        _: gtsam.CustomFactor, values: gtsam.Values, H: gtsam.JacobianVector | None
    ) -> FloatArray:
        R_nb = values.atPose3(pose_key).rotation().matrix()
        bias = 0.0 if bias_key is None else float(values.atVector(bias_key)[0])
        A = _rz(bias) @ R_nb
        e = _log(A @ R_b_s @ R_sn)
        if H is not None:
            J = so3_left_jacobian_inverse(e)
            H[0] = np.hstack([J @ A, np.zeros((3, 3))])
            if bias_key is not None:
                H[1] = (J @ _E_Z).reshape(3, 1)
        return e

    return gtsam.CustomFactor(noise, keys, error)


def _log(R: FloatArray) -> FloatArray:
    """Rotation vector of ``R`` (rad)."""
    return np.asarray(gtsam.Rot3.Logmap(gtsam.Rot3(R)), dtype=np.float64)
