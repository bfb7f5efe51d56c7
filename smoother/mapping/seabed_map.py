"""One trajectory's seabed map: points, grid, crossovers, files and the summary facts.

:func:`build_map` turns an estimate and the DVL's beam ranges into a :class:`SeabedMap`
(no files); :func:`write_map` writes its files (:mod:`smoother.mapping.files`) and
:func:`map_summary` gives the ``seabed`` entry of ``summary.json``:

- ``points``, ``geometry`` (where the beam directions came from), ``mounting`` (where the
  DVL's rotation came from: the configuration, with the estimated boresight where the
  estimate has one, turned by the beams' tilt where that was applied), ``sigma_h_m`` and
  ``sigma_v_m`` (median per-point sigmas);
- ``dvl_tilt``: the DVL's tilt about body x and y found from the crossings' beams
  (:mod:`smoother.mapping.beam_tilt`), whether the beams were placed with it
  (``applied``: determined to ``MAX_APPLIED_SIGMA_DEG`` and significant, chi-square of
  its two angles above :data:`SIGNIFICANT_CHI2`) and in how many ``rounds`` (each maps
  the points and crossings again with the tilt so far, until a round's further tilt is
  not significant or after :data:`TILT_ROUNDS`);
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
from numpy.typing import NDArray

from smoother.config.model import Config
from smoother.errors import MapError
from smoother.estimate import Estimate
from smoother.mapping import files
from smoother.mapping.beam_tilt import DETERMINED_TILT, BeamTilt, beam_tilt
from smoother.mapping.crossovers import (
    Crossing,
    CrossoverOptions,
    find_crossings,
    recheck_crossings,
)
from smoother.mapping.grid import BathymetryGrid, GridSpec, grid_points
from smoother.mapping.points import (
    BeamMounting,
    SeabedPoints,
    beam_geometry,
    beam_mounting,
    seabed_points,
)
from smoother.mapping.registration import DETERMINED
from smoother.rotations import so3_exp
from smoother.streams import SensorData

FloatArray = NDArray[np.float64]

#: Mapping rounds at most when the beams' tilt is applied.
TILT_ROUNDS = 3
#: A tilt is applied when both its 1-sigmas are at most this (deg) ...
MAX_APPLIED_SIGMA_DEG = 0.25
#: ... and its chi-square (two angles) exceeds this: 3 sigma (p = 0.0027).
SIGNIFICANT_CHI2 = 11.83


@dataclass(frozen=True)
class MapOptions:
    """Grid cell (m), mesh voxel (m), whether to write the mesh, the crossover options,
    whether to find the DVL's tilt from the crossings and place the beams with it."""

    cell_m: float = 1.0
    voxel_m: float = 0.25
    mesh: bool = True
    crossovers: CrossoverOptions = field(default_factory=CrossoverOptions)
    tilt: bool = True


@dataclass(frozen=True)
class SeabedMap:
    """The map of one estimate: its points, grid, crossings, where the beam geometry and
    the DVL's rotation came from, the beams' tilt (``None`` when not looked for) and the
    time each stage took (s)."""

    estimator: str
    points: SeabedPoints
    grid: BathymetryGrid
    crossings: tuple[Crossing, ...]
    geometry: str
    mounting: str
    stage_seconds: dict[str, float]
    tilt: MapTilt | None = None

    @property
    def determined(self) -> tuple[Crossing, ...]:
        """The crossings whose horizontal offset the terrain determines."""
        return tuple(c for c in self.crossings if c.registration.status == DETERMINED)


@dataclass(frozen=True)
class MapTilt:
    """The beams' tilt: ``applied_b`` (2,) rad the beams were placed with (about body x
    and y, zero when none), the last round's further tilt ``residual`` (not applied: not
    significant, or the last round), the rounds mapped."""

    residual: BeamTilt
    applied_b: FloatArray
    rounds: int

    @property
    def theta_b(self) -> FloatArray:
        """The best estimate of the tilt against the mounting before any was applied."""
        return self.applied_b + self.residual.theta_b

    def to_json(self) -> dict[str, Any]:
        """The ``dvl_tilt`` entry of the summary (degrees; module docstring)."""
        entry = self.residual.to_json()
        if self.residual.status == DETERMINED_TILT:
            entry["about_body_xy_deg"] = np.degrees(self.theta_b).tolist()
        return {
            **entry,
            "applied": bool(self.applied_b.any()),
            "applied_about_body_xy_deg": np.degrees(self.applied_b).tolist(),
            "rounds": self.rounds,
        }


def _significant(tilt: BeamTilt) -> bool:
    """Determined well enough to place the beams with, and distinguishable from none."""
    if tilt.status != DETERMINED_TILT:
        return False
    if float(np.max(np.degrees(tilt.sigma_b))) > MAX_APPLIED_SIGMA_DEG:
        return False
    return float(tilt.theta_b @ np.linalg.solve(tilt.cov, tilt.theta_b)) > SIGNIFICANT_CHI2


def _tilted(mounting: BeamMounting, theta_b: FloatArray) -> BeamMounting:
    """``mounting`` turned by ``Exp(theta_x, theta_y, 0)`` about the body axes."""
    R = so3_exp(np.array([theta_b[0], theta_b[1], 0.0])) @ mounting.R_b_dvl
    return BeamMounting(R, mounting.t_b_dvl, f"{mounting.source}, turned by the beams' tilt")


def build_map(
    estimate: Estimate,
    data: SensorData,
    config: Config,
    options: MapOptions | None = None,
) -> SeabedMap:
    """Points, grid and crossovers of ``estimate`` (MapError without beam ranges); with
    ``options.tilt`` the beams' tilt (module docstring)."""
    options = options or MapOptions()
    spec = config.sensors.dvl
    if data.dvl is None or spec is None:
        raise MapError(
            "the mission has no DVL (stream or [sensors.dvl]): the seabed is mapped from the "
            "DVL's beam ranges"
        )
    clock = {"points": 0.0, "crossovers": 0.0, "tilt": 0.0}
    geometry = beam_geometry(data.dvl, spec)
    configured = beam_mounting(estimate, spec)
    mounting, applied_b = configured, np.zeros(2)
    residual: BeamTilt | None = None
    crossings: tuple[Crossing, ...] = ()
    rounds = 0
    while True:
        rounds += 1
        started = time.perf_counter()
        points = seabed_points(estimate, data.dvl, spec, geometry, mounting)
        clock["points"] += time.perf_counter() - started
        started = time.perf_counter()
        crossings = tuple(
            recheck_crossings(points, crossings, options.crossovers)
            if crossings
            else find_crossings(points, options.crossovers)
        )
        clock["crossovers"] += time.perf_counter() - started
        if not options.tilt:
            break
        started = time.perf_counter()
        residual = beam_tilt(estimate, data.dvl, geometry, mounting, points, crossings=crossings)
        clock["tilt"] += time.perf_counter() - started
        if rounds == TILT_ROUNDS or not _significant(residual):
            break
        applied_b = applied_b + residual.theta_b
        mounting = _tilted(configured, applied_b)
    started = time.perf_counter()
    grid = grid_points(points.p_n, points.sigma_v, GridSpec.covering(points.p_n, options.cell_m))
    clock["grid"] = time.perf_counter() - started
    return SeabedMap(
        estimate.estimator,
        points,
        grid,
        crossings,
        geometry.source,
        mounting.source,
        clock,
        None if residual is None else MapTilt(residual, applied_b, rounds),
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
        "dvl_tilt": None if seabed.tilt is None else seabed.tilt.to_json(),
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
