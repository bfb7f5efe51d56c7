"""Quaternion operations over whole trajectories, (N, 4) arrays of ``q_nb_wxyz``.

Hamilton, scalar first, ``q_nb`` represents ``R_nb`` (body to NED), as in
:mod:`smoother.rotations`, whose functions take one quaternion at a time.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

_NLERP_BELOW = 1e-6  # rad: below this half-angle slerp and nlerp agree to rounding


def normalize(q_wxyz: FloatArray) -> FloatArray:
    """Unit quaternions (N, 4)."""
    q = np.asarray(q_wxyz, dtype=float)
    result: FloatArray = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return result


def to_rotation_matrices(q_wxyz: FloatArray) -> FloatArray:
    """``R_nb`` (N, 3, 3) of unit quaternions (N, 4) (normalised first)."""
    w, x, y, z = normalize(q_wxyz).T
    R = np.empty((w.shape[0], 3, 3))
    R[:, 0, 0] = 1 - 2 * (y * y + z * z)
    R[:, 0, 1] = 2 * (x * y - w * z)
    R[:, 0, 2] = 2 * (x * z + w * y)
    R[:, 1, 0] = 2 * (x * y + w * z)
    R[:, 1, 1] = 1 - 2 * (x * x + z * z)
    R[:, 1, 2] = 2 * (y * z - w * x)
    R[:, 2, 0] = 2 * (x * z - w * y)
    R[:, 2, 1] = 2 * (y * z + w * x)
    R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def yaw(q_wxyz: FloatArray) -> FloatArray:
    """Heading (rad, clockwise from north, ZYX Euler yaw) of ``q_nb_wxyz`` (N, 4).

    ``psi = atan2(R_nb[1, 0], R_nb[0, 0]) = atan2(2 (w z + x y), 1 - 2 (y^2 + z^2))``.
    """
    w, x, y, z = normalize(q_wxyz).T
    result: FloatArray = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return result


def multiply(p_wxyz: FloatArray, q_wxyz: FloatArray) -> FloatArray:
    """Hamilton products ``p (x) q`` row by row; either side may be a single (4,) quaternion."""
    p = np.asarray(p_wxyz, dtype=float)
    q = np.asarray(q_wxyz, dtype=float)
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def slerp(q0_wxyz: FloatArray, q1_wxyz: FloatArray, alpha: FloatArray) -> FloatArray:
    """Spherical linear interpolation row by row, ``alpha`` in [0, 1] (N,), shortest arc.

    ``q(alpha) = sin((1 - alpha) theta) / sin(theta) q0 + sin(alpha theta) / sin(theta) q1``
    with ``cos(theta) = |q0 . q1|`` (``q1`` negated when the dot product is
    negative); normalised linear interpolation where ``theta`` is tiny.
    """
    q0 = normalize(q0_wxyz)
    q1 = normalize(q1_wxyz)
    a = np.asarray(alpha, dtype=float)[:, None]
    dot = np.sum(q0 * q1, axis=1)
    q1 = np.where((dot < 0.0)[:, None], -q1, q1)
    theta = np.arccos(np.clip(np.abs(dot), 0.0, 1.0))[:, None]
    small = theta < _NLERP_BELOW
    sin_theta = np.where(small, 1.0, np.sin(theta))
    w0 = np.where(small, 1.0 - a, np.sin((1.0 - a) * theta) / sin_theta)
    w1 = np.where(small, a, np.sin(a * theta) / sin_theta)
    return normalize(w0 * q0 + w1 * q1)
