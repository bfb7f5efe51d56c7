"""A cache of the discrete process noise ``Q_D(T)`` for the step lengths that recur.

A filter steps between consecutive stamps of all its sensors, so a few step
lengths ``T`` recur (the IMU period, and its splits at the stamps of the DVL,
the depth sensor or the thruster inputs) among many that occur once or twice.
Keeping the last few ``Q_D`` saves recomputing them at most steps.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class NoiseCache:
    """``Q_D(T)`` of ``compute``, kept for the last ``size`` distinct step lengths (s).

    The kept matrices are shared by every step of that length and read-only.
    """

    def __init__(self, compute: Callable[[float], FloatArray], size: int = 16) -> None:
        self._compute = compute
        self._size = size
        self._kept: dict[float, FloatArray] = {}

    def __call__(self, dt: float) -> FloatArray:
        """``Q_D`` over ``dt`` seconds."""
        Q = self._kept.get(dt)
        if Q is None:
            if len(self._kept) >= self._size:
                del self._kept[next(iter(self._kept))]  # the oldest
            Q = self._kept[dt] = self._compute(dt)
            Q.flags.writeable = False
        return Q
