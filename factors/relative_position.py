"""Relative position factor between two poses, in the nav frame: a terrain loop closure.

Two passes of the vehicle over the same seabed give, by registering their seabed
patches, the difference of their navigation errors; with the positions the map was made
from, that is a measurement ``z`` (m, NED) of ``p_n(j) - p_n(i)``, the position of pose
``j`` (the later pass) minus pose ``i`` (the earlier). Error::

    e = A ((p_n(j) - p_n(i)) - z)

with ``A`` (m x 3) the measured directions: ``[[1, 0, 0], [0, 1, 0]]`` for a horizontal
offset the terrain fixes both ways, one unit row ``[u_n, u_e, 0]`` when it fixes one
direction only (straight sand waves), the identity for a 3-D closure. The noise is the
registration's covariance in those directions (m^2), optionally robust.

Jacobians, with the ``Pose3`` tangent ``[dtheta_b, dp_b]`` and ``p_n + R_nb dp_b``::

    de/dxi_i = -A [0, R_nb(i)],    de/dxi_j = A [0, R_nb(j)]

A CustomFactor: GTSAM's built-in relative factors (``BetweenFactorPose3``,
``PoseToPointFactor``) measure in pose ``i``'s body frame, and none takes a nav-frame
difference of two poses' translations with a selection of directions. The factor joins
keyframes far apart in time, so it belongs in the batch pass only (a Python-held
``Values``: no copy per callback), never inside the fixed-lag smoother.
"""

from __future__ import annotations

import gtsam
import numpy as np

from factors._linalg import FloatArray, as_vector
from factors.noise import RobustSpec, robustify


def relative_position_factor(
    pose_i: int,
    pose_j: int,
    measured_n: FloatArray,
    *,
    directions: FloatArray,
    covariance: FloatArray,
    robust: RobustSpec | None = None,
) -> gtsam.CustomFactor:
    """Factor on ``p_n(pose_j) - p_n(pose_i) = measured_n`` (m, NED) along the rows of
    ``directions`` (m x 3), whose errors have ``covariance`` (m x m, m^2)."""
    z = as_vector(measured_n, 3, "measured_n")
    A = np.atleast_2d(np.asarray(directions, dtype=np.float64))
    rows = A.shape[0]
    if A.shape != (rows, 3) or not 1 <= rows <= 3 or not np.all(np.isfinite(A)):
        raise ValueError(f"directions must be 1-3 finite rows of 3, got shape {A.shape}")
    cov = np.asarray(covariance, dtype=np.float64).reshape(rows, rows)
    if not np.all(np.isfinite(cov)) or np.any(np.linalg.eigvalsh(0.5 * (cov + cov.T)) <= 0.0):
        raise ValueError(f"covariance must be finite and positive definite, got {cov}")
    noise = robustify(gtsam.noiseModel.Gaussian.Covariance(0.5 * (cov + cov.T)), robust)
    zeros = np.zeros((rows, 3))

    def error(
        _: gtsam.CustomFactor, values: gtsam.Values, H: gtsam.JacobianVector | None
    ) -> FloatArray:
        pose_a = values.atPose3(pose_i)
        pose_b = values.atPose3(pose_j)
        if H is not None:
            H[0] = np.hstack([zeros, -A @ pose_a.rotation().matrix()])
            H[1] = np.hstack([zeros, A @ pose_b.rotation().matrix()])
        result: FloatArray = A @ (pose_b.translation() - pose_a.translation() - z)
        return result

    return gtsam.CustomFactor(noise, [pose_i, pose_j], error)
