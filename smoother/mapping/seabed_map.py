"""One trajectory's seabed map: points, grid, crossovers, files and the summary facts.

:func:`build_map` turns an estimate and the DVL's beam ranges into a :class:`SeabedMap`
(no files); :func:`write_map` writes its files (:mod:`smoother.mapping.files`) and
:func:`map_summary` gives the ``seabed`` entry of ``summary.json``:

- ``points``, ``geometry`` (where the beam directions came from), ``mounting`` (where the
  DVL's rotation came from: the configuration, with the estimated boresight where the
  estimate has one), ``sigma_h_m`` and
  ``sigma_v_m`` (median per-point sigmas);
- ``grid`` (definition, filled cells), ``files``, ``mesh`` (vertices, triangles);
- ``crossovers``: ``count``, ``determined``, ``height_rms_m`` and ``height_robust_spread_m``
  pooled over every crossing's common cells, ``offset_rms_m`` over the determined
  registrations' horizontal offsets, and ``crossings`` (each crossing's passes, height
  check and registration, :mod:`smoother.mapping.crossovers`). These measure the
  navigation's consistency without any ground truth: two passes over the same seabed
  disagree by their navigation errors' difference.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from smoother.config.model import Config
from smoother.errors import MapError
from smoother.estimate import Estimate
from smoother.mapping import files
from smoother.mapping.crossovers import Crossing, CrossoverOptions, find_crossings
from smoother.mapping.grid import BathymetryGrid, GridSpec, grid_points
from smoother.mapping.points import SeabedPoints, beam_geometry, beam_mounting, seabed_points
from smoother.mapping.registration import DETERMINED
from smoother.streams import SensorData


@dataclass(frozen=True)
class MapOptions:
    """Grid cell (m), mesh voxel (m), whether to write the mesh, the crossover options."""

    cell_m: float = 1.0
    voxel_m: float = 0.25
    mesh: bool = True
    crossovers: CrossoverOptions = field(default_factory=CrossoverOptions)


@dataclass(frozen=True)
class SeabedMap:
    """The map of one estimate: its points, grid, crossings, where the beam geometry and
    the DVL's rotation came from, and the time each stage took (s)."""

    estimator: str
    points: SeabedPoints
    grid: BathymetryGrid
    crossings: tuple[Crossing, ...]
    geometry: str
    mounting: str
    stage_seconds: dict[str, float]

    @property
    def determined(self) -> tuple[Crossing, ...]:
        """The crossings whose horizontal offset the terrain determines."""
        return tuple(c for c in self.crossings if c.registration.status == DETERMINED)


def build_map(
    estimate: Estimate, data: SensorData, config: Config, options: MapOptions | None = None
) -> SeabedMap:
    """Points, grid and crossovers of ``estimate`` (MapError without beam ranges)."""
    options = options or MapOptions()
    spec = config.sensors.dvl
    if data.dvl is None or spec is None:
        raise MapError(
            "the mission has no DVL (stream or [sensors.dvl]): the seabed is mapped from the "
            "DVL's beam ranges"
        )
    clock: dict[str, float] = {}
    started = time.perf_counter()
    geometry = beam_geometry(data.dvl, spec)
    mounting = beam_mounting(estimate, spec)
    points = seabed_points(estimate, data.dvl, spec, geometry, mounting)
    clock["points"] = time.perf_counter() - started
    started = time.perf_counter()
    grid = grid_points(points.p_n, points.sigma_v, GridSpec.covering(points.p_n, options.cell_m))
    clock["grid"] = time.perf_counter() - started
    started = time.perf_counter()
    crossings = tuple(find_crossings(points, options.crossovers))
    clock["crossovers"] = time.perf_counter() - started
    return SeabedMap(
        estimate.estimator, points, grid, crossings, geometry.source, mounting.source, clock
    )


def write_map(
    folder: Path, seabed: SeabedMap, config: Config, options: MapOptions | None = None
) -> dict[str, Any]:
    """Write the map's files into ``folder``; returns the ``seabed`` summary entry."""
    options = options or MapOptions()
    started = time.perf_counter()
    written = list(files.write_points(folder, seabed.points))
    mesh = None
    if options.mesh:
        mesh = files.write_mesh(folder, seabed.points, options.voxel_m)
        written.append(files.MESH_PLY)
    written.append(files.write_grid(folder, seabed.grid, config.origin))
    seconds = {**seabed.stage_seconds, "files": time.perf_counter() - started}
    return {
        **map_summary(seabed),
        "files": written,
        "mesh": None if mesh is None else mesh.to_json(),
        "stage_seconds": seconds,
    }


def map_summary(seabed: SeabedMap) -> dict[str, Any]:
    """The ``seabed`` entry of summary.json without the files (module docstring)."""
    points = seabed.points
    crossings = seabed.crossings
    return {
        "estimator": seabed.estimator,
        "points": len(points),
        "geometry": seabed.geometry,
        "mounting": seabed.mounting,
        "sigma_h_m": float(np.median(points.sigma_h)),
        "sigma_v_m": float(np.median(points.sigma_v)),
        "grid": {**seabed.grid.spec.to_json(), "filled_cells": seabed.grid.filled},
        "crossovers": crossover_summary(crossings),
    }


def crossover_summary(crossings: tuple[Crossing, ...]) -> dict[str, Any]:
    """Counts and pooled statistics of the crossings (module docstring)."""
    determined = [c for c in crossings if c.registration.status == DETERMINED]
    cells = sum(c.height.cells for c in crossings)
    pooled = (
        math.sqrt(
            sum(c.height.cells * c.height.rms_m**2 for c in crossings if c.height.cells) / cells
        )
        if cells
        else None
    )
    spreads = [c.height.robust_spread_m for c in crossings if c.height.cells]
    offsets = [float(np.linalg.norm(c.registration.offset_n)) for c in determined]
    return {
        "count": len(crossings),
        "determined": len(determined),
        "height_rms_m": pooled,
        "height_robust_spread_m": float(np.median(spreads)) if spreads else None,
        "offset_rms_m": float(np.sqrt(np.mean(np.square(offsets)))) if offsets else None,
        "crossings": [c.to_json() for c in crossings],
    }
