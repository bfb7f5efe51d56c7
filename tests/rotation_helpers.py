"""Rotation helpers of the tests (references independent of smoother.rotations)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

FloatArray = NDArray[np.float64]


def so3_exp(phi: FloatArray) -> FloatArray:
    """The rotation matrix ``Exp(phi)`` of a rotation vector (rad), from scipy."""
    result: FloatArray = Rotation.from_rotvec(np.asarray(phi, dtype=float)).as_matrix()
    return result


def rotation_polynomial(q_wxyz: FloatArray) -> FloatArray:
    """The rotation-matrix polynomial of a scalar-first quaternion, without normalisation."""
    w, x, y, z = q_wxyz
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
