"""Depth factor: vertical position of the pressure sensor (m, positive down).

Measurement model::

    h(X) = e_z^T (p_n + R_nb t_b_depth)

with ``t_b_depth`` the pressure sensor's position in the body (m) and depth
from pressure computed by the caller (``(p - p_atm) / (rho g)``).

This is exactly the third row of GTSAM's built-in ``GPSFactorArm``
(``p_n + R_nb t_b_arm - z``), so the factor is that built-in with measurement
``[0, 0, depth]`` and a diagonal noise whose north and east precisions are zero
(``noiseModel.Diagonal.Precisions([0, 0, 1/sigma^2])``): the whitened error and
the linearisation have zero rows for north and east, and the cost is
``(h - depth)^2 / (2 sigma^2)``. Being a C++ factor it costs nothing extra
inside iSAM2, unlike a Python CustomFactor. ``factor.dim()`` reports 3; one
row carries information.
"""

from __future__ import annotations

import gtsam
import numpy as np

from factors._linalg import FloatArray, as_vector, positive
from factors.noise import RobustSpec, robustify


def depth_factor(
    pose_key: int,
    depth: float,
    *,
    t_b_depth: FloatArray,
    sigma: float,
    robust: RobustSpec | None = None,
) -> gtsam.GPSFactorArm:
    """Depth factor on ``pose_key``: ``depth`` (m, down) of the sensor at ``t_b_depth`` (m)."""
    measured_depth = float(depth)
    if not np.isfinite(measured_depth):
        raise ValueError(f"depth must be finite, got {depth}")
    precision = 1.0 / positive(sigma, "depth sigma") ** 2
    gaussian = gtsam.noiseModel.Diagonal.Precisions(np.array([0.0, 0.0, precision]))
    return gtsam.GPSFactorArm(
        pose_key,
        np.array([0.0, 0.0, measured_depth]),
        as_vector(t_b_depth, 3, "t_b_depth"),
        robustify(gaussian, robust),
    )
