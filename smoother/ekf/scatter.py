"""Filling fixed blocks of a fixed-shape matrix from one flat list of numbers.

The EKFs' Jacobians have a fixed sparsity pattern. Computing the non-zero
blocks with scalar arithmetic and writing them with a single indexed
assignment costs a few microseconds per step, where one numpy call per block
would cost tens: this matters at ~500k filter epochs per hour of data.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class BlockScatter:
    """``fill(values)`` returns ``base`` with the listed blocks overwritten.

    ``values`` holds the blocks one after another, each row-major, in the
    order of ``blocks`` (pairs of row and column slices).
    """

    def __init__(self, base: FloatArray, blocks: Sequence[tuple[slice, slice]]) -> None:
        self._base = np.ascontiguousarray(base, dtype=float)
        n_cols = self._base.shape[1]
        index = [
            i * n_cols + j
            for rows, cols in blocks
            for i in range(rows.start, rows.stop)
            for j in range(cols.start, cols.stop)
        ]
        self._index = np.asarray(index, dtype=np.intp)
        self.size = len(index)

    def fill(self, values: Sequence[float]) -> FloatArray:
        """A new matrix: the base with the blocks set to ``values``."""
        out = self._base.copy()
        out.ravel()[self._index] = values
        return out
