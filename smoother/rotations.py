"""Rotations, quaternions and the fixed body-frame change between ROS (FLU) and SNAME (FRD).

Conventions:
- ``R_ab`` rotates vectors from frame ``b`` into frame ``a``: ``x_a = R_ab @ x_b``.
- Quaternions are Hamilton, unit, and their storage order is in the name:
  ``q_nb_wxyz`` (scalar first) or ``q_nb_xyzw`` (ROS / TUM order). ``q_nb``
  represents ``R_nb`` (body to nav), and its kinematics are
  ``q_dot = 1/2 q (x) [0, omega_b] = 1/2 S(omega_b) q`` (paper eq. 27d, 28).
- Euler angles are ZYX (yaw, pitch, roll): ``R_nb = Rz(yaw) Ry(pitch) Rx(roll)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: FRD body vectors to FLU body vectors (and back: the matrix is its own inverse).
R_FLU_FRD: FloatArray = np.diag([1.0, -1.0, -1.0])
#: ENU vectors to NED vectors (and back: the matrix is its own inverse).
R_NED_ENU: FloatArray = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def skew(a: FloatArray) -> FloatArray:
    """Cross-product matrix ``S(a)`` with ``S(a) @ b = a x b`` (paper eq. 12)."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def quat_wxyz_to_R(q_wxyz: FloatArray) -> FloatArray:
    """Rotation matrix of a unit quaternion stored scalar first (normalises it)."""
    w, x, y, z = np.asarray(q_wxyz, dtype=float) / np.linalg.norm(q_wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def quat_wxyz_to_R_d_q(q_wxyz: FloatArray) -> FloatArray:
    """Derivative of :func:`quat_wxyz_to_R` without normalisation: shape (3, 3, 4).

    ``out[:, :, k] = d R(q) / d q_k`` for the polynomial map above, which is the
    rotation of ``q`` when ``|q| = 1``; filters that keep ``q`` normalised use it
    as the measurement Jacobian with respect to the quaternion states.
    """
    w, x, y, z = q_wxyz
    d_w = 2 * np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    d_x = 2 * np.array([[0.0, y, z], [y, -2 * x, -w], [z, w, -2 * x]])
    d_y = 2 * np.array([[-2 * y, x, w], [x, 0.0, z], [-w, z, -2 * y]])
    d_z = 2 * np.array([[-2 * z, -w, x], [w, -2 * z, y], [x, y, 0.0]])
    return np.stack([d_w, d_x, d_y, d_z], axis=2)


def R_to_quat_wxyz(R: FloatArray) -> FloatArray:
    """Unit quaternion (scalar first, w >= 0) of a rotation matrix."""
    m = np.asarray(R, dtype=float)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0.0:
        s = 2.0 * np.sqrt(trace + 1.0)
        q = np.array(
            [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
        )
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = np.array(
            [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
        )
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = np.array(
            [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
        )
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = np.array(
            [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
        )
    q /= np.linalg.norm(q)
    return q if q[0] >= 0.0 else -q


def wxyz_to_xyzw(q_wxyz: FloatArray) -> FloatArray:
    """Reorder a quaternion (or an (N, 4) array of them) from scalar first to scalar last."""
    q = np.asarray(q_wxyz, dtype=float)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def xyzw_to_wxyz(q_xyzw: FloatArray) -> FloatArray:
    """Reorder a quaternion (or an (N, 4) array of them) from scalar last to scalar first."""
    q = np.asarray(q_xyzw, dtype=float)
    return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)


def rpy_to_R(roll: float, pitch: float, yaw: float) -> FloatArray:
    """``R = Rz(yaw) Ry(pitch) Rx(roll)`` (radians, ZYX Euler angles)."""
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def R_to_rpy(R: FloatArray) -> FloatArray:
    """ZYX Euler angles ``[roll, pitch, yaw]`` (radians) of a rotation matrix."""
    roll = np.arctan2(R[2, 1], R[2, 2])
    pitch = -np.arcsin(np.clip(R[2, 0], -1.0, 1.0))
    yaw = np.arctan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def so3_exp(phi: FloatArray) -> FloatArray:
    """Rodrigues' formula: the rotation ``exp(S(phi))`` of a rotation vector (radians)."""
    angle = float(np.linalg.norm(phi))
    K = skew(phi)
    if angle < 1e-8:
        return np.eye(3) + K + 0.5 * K @ K
    a = float(np.sin(angle) / angle)
    b = float((1.0 - np.cos(angle)) / angle**2)
    return np.eye(3) + a * K + b * (K @ K)


def so3_log(R: FloatArray) -> FloatArray:
    """Rotation vector (radians) of a rotation matrix; inverse of :func:`so3_exp`."""
    q = R_to_quat_wxyz(R)
    s = float(np.linalg.norm(q[1:]))
    if s < 1e-12:
        return 2.0 * q[1:]
    angle = 2.0 * float(np.arctan2(s, q[0]))
    result: FloatArray = (angle / s) * q[1:]
    return result


def wrap_angle(angle: FloatArray | float) -> FloatArray | float:
    """Wrap an angle (radians) into ``[-pi, pi)``."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi
