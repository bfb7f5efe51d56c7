"""A regular bathymetry grid: per cell the mean depth, its standard deviation and the count.

Cells are ``cell_m`` squares aligned with north and east; cell ``(i, j)`` covers
``north0 + i cell_m <= n < north0 + (i + 1) cell_m`` and the same in east from
``east0``. Per cell: ``mean`` depth (m, positive down), ``std`` (m, the spread of the
points' depths, 0 for a single point), ``count`` and the mean per-point vertical sigma
``sigma_v`` (m); NaN where a cell holds no point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]


@dataclass(frozen=True)
class GridSpec:
    """Where the cells are: the south-west corner ``(north0, east0)`` (m, NED), the cell size
    (m) and ``shape`` (rows along north, columns along east)."""

    north0: float
    east0: float
    cell_m: float
    shape: tuple[int, int]

    @classmethod
    def covering(cls, p_n: FloatArray, cell_m: float) -> GridSpec:
        """The smallest grid of ``cell_m`` cells on multiples of ``cell_m`` holding ``p_n``."""
        north0 = math.floor(float(np.min(p_n[:, 0])) / cell_m) * cell_m
        east0 = math.floor(float(np.min(p_n[:, 1])) / cell_m) * cell_m
        rows = math.floor((float(np.max(p_n[:, 0])) - north0) / cell_m) + 1
        cols = math.floor((float(np.max(p_n[:, 1])) - east0) / cell_m) + 1
        return cls(north0, east0, cell_m, (rows, cols))

    def cell_of(self, p_n: FloatArray) -> tuple[Int64Array, Int64Array]:
        """Row and column of each point (outside the grid: -1 or beyond the shape)."""
        rows = np.floor((p_n[:, 0] - self.north0) / self.cell_m).astype(np.int64)
        cols = np.floor((p_n[:, 1] - self.east0) / self.cell_m).astype(np.int64)
        return rows, cols

    def to_json(self) -> dict[str, object]:
        """The definition, for ``bathymetry.npz`` and summaries."""
        return {
            "north0_m": self.north0,
            "east0_m": self.east0,
            "cell_m": self.cell_m,
            "rows": self.shape[0],
            "cols": self.shape[1],
        }


@dataclass(frozen=True)
class BathymetryGrid:
    """Cell statistics on a :class:`GridSpec` (module docstring); arrays of ``spec.shape``."""

    spec: GridSpec
    mean: FloatArray
    std: FloatArray
    count: Int64Array
    sigma_v: FloatArray

    @property
    def filled(self) -> int:
        """Cells holding at least one point."""
        return int(np.count_nonzero(self.count))


def grid_points(p_n: FloatArray, sigma_v: FloatArray, spec: GridSpec) -> BathymetryGrid:
    """Grid the depths ``p_n[:, 2]`` of the points inside ``spec``."""
    rows, cols = spec.cell_of(p_n)
    inside = (rows >= 0) & (rows < spec.shape[0]) & (cols >= 0) & (cols < spec.shape[1])
    flat = rows[inside] * spec.shape[1] + cols[inside]
    size = spec.shape[0] * spec.shape[1]
    depth = p_n[inside, 2]
    count = np.bincount(flat, minlength=size)
    total = np.bincount(flat, weights=depth, minlength=size)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = total / count
        square = np.bincount(flat, weights=(depth - mean[flat]) ** 2, minlength=size)
        std = np.sqrt(square / count)
        sigma = np.bincount(flat, weights=sigma_v[inside], minlength=size) / count
    empty = count == 0
    shape = spec.shape
    return BathymetryGrid(
        spec=spec,
        mean=np.where(empty, np.nan, mean).reshape(shape),
        std=np.where(empty, np.nan, std).reshape(shape),
        count=count.reshape(shape).astype(np.int64),
        sigma_v=np.where(empty, np.nan, sigma).reshape(shape),
    )
