"""Small dense helpers shared by the factor modules."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def skew(a: FloatArray) -> FloatArray:
    """Cross-product matrix ``[a]x`` with ``[a]x @ b = a x b``."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """``a x b`` for 3-vectors (``np.cross`` costs about 20x more on single vectors)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def as_vector(value: ArrayLike, size: int, name: str) -> FloatArray:
    """``value`` as a finite float vector of length ``size``, or ValueError naming ``name``."""
    array = np.asarray(value, dtype=np.float64).reshape(-1)
    if array.shape != (size,):
        raise ValueError(f"{name} must have {size} elements, got shape {np.shape(value)}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite, got {array}")
    return array


def as_rotation(value: ArrayLike, name: str) -> FloatArray:
    """``value`` as a 3x3 rotation matrix (orthonormal, det +1), or ValueError naming ``name``."""
    matrix = np.asarray(value, dtype=np.float64)
    if matrix.shape != (3, 3):
        raise ValueError(f"{name} must be a 3x3 rotation matrix, got shape {matrix.shape}")
    if not np.allclose(matrix @ matrix.T, np.eye(3), atol=1e-9) or np.linalg.det(matrix) < 0.0:
        raise ValueError(f"{name} is not a rotation matrix (orthonormal, det +1): {matrix}")
    return matrix


def positive(value: float, name: str) -> float:
    """``value`` as a float if finite and > 0, else ValueError naming ``name``."""
    number = float(value)
    if not (np.isfinite(number) and number > 0.0):
        raise ValueError(f"{name} must be a positive finite number, got {value}")
    return number
