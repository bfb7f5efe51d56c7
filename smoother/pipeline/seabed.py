"""The seabed map of a reconstruction: ``reconstruct --map``, ``hydronav map RUN_DIR`` and
the maps per estimator of ``hydronav compare``.

:func:`map_into` maps one estimate and writes the files into its output folder
(:mod:`smoother.mapping`); :func:`map_run_folder` does the same afterwards for a folder
``hydronav reconstruct`` (or ``batch``) wrote: it reads the bags and the configuration
that folder's ``summary.json`` records (``inputs``), the trajectory (``trajectory.csv``:
the pose marginals' diagonals) and adds the ``seabed`` entry to ``summary.json``.
:func:`unmappable` says why a mission cannot be mapped (no beam ranges, no extra) and
:func:`map_estimates` maps several estimates of one mission (a comparison's runs), each
failure recorded, not raised.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from smoother.config.model import Config
from smoother.errors import MapError
from smoother.estimate import (
    SUMMARY_JSON,
    TRAJECTORY_CSV,
    Estimate,
    read_trajectory_csv,
    write_summary,
)
from smoother.mapping.files import require
from smoother.mapping.seabed_map import MapOptions, SeabedMap, build_map, write_map
from smoother.streams import SensorData


def check_extra() -> None:
    """MapError in one line unless open3d and rasterio import (the ``hydronav[3d]`` extra)."""
    require("open3d")
    require("rasterio")


def has_beam_ranges(data: SensorData, config: Config) -> bool:
    """Whether the mission's DVL stream (configured in ``[sensors.dvl]``) has a beam range."""
    dvl = data.dvl
    return (
        dvl is not None
        and config.sensors.dvl is not None
        and dvl.beam_ranges.shape[1] > 0
        and bool(np.isfinite(dvl.beam_ranges).any())
    )


def unmappable(data: SensorData, config: Config) -> str | None:
    """Why the mission's seabed cannot be mapped (one line), or ``None`` when it can: it
    needs the DVL's beam ranges and the ``hydronav[3d]`` extra."""
    if not has_beam_ranges(data, config):
        return "the DVL topic carries no beam ranges"
    try:
        check_extra()
    except MapError as err:
        return str(err)
    return None


def map_estimates(
    estimates: Mapping[str, Estimate],
    data: SensorData,
    config: Config,
    options: MapOptions | None = None,
) -> tuple[dict[str, SeabedMap], dict[str, str]]:
    """The map of each estimate (:func:`~smoother.mapping.seabed_map.build_map`, no files)
    and, for those that cannot be mapped, the reason (one line), by the same names."""
    maps: dict[str, SeabedMap] = {}
    errors: dict[str, str] = {}
    for name, estimate in estimates.items():
        try:
            maps[name] = build_map(estimate, data, config, options)
        except MapError as err:
            errors[name] = str(err)
    return maps, errors


def map_into(
    folder: Path,
    estimate: Estimate,
    data: SensorData,
    config: Config,
    options: MapOptions | None = None,
) -> tuple[SeabedMap, dict[str, Any]]:
    """Map ``estimate``, write the files into ``folder``; the map and its summary entry."""
    seabed = build_map(estimate, data, config, options)
    return seabed, write_map(folder, seabed, config, options)


@dataclass(frozen=True)
class MappedRun:
    """A run folder mapped afterwards: the map, the updated summary, the data and config."""

    seabed: SeabedMap
    summary: dict[str, Any]
    estimate: Estimate
    data: SensorData
    config: Config
    bags: tuple[Path, ...]


def map_run_folder(run_dir: Path, options: MapOptions | None = None) -> MappedRun:
    """Map the reconstruction in ``run_dir`` (module docstring); MapError naming the file
    and the fix when the folder is not one."""
    from smoother.bag import read_mission
    from smoother.config.loader import load_config

    run_dir = Path(run_dir)
    summary_path = run_dir / SUMMARY_JSON
    try:
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise MapError(
            f"{summary_path}: cannot read it ({err}): give a folder written by hydronav reconstruct"
        ) from err
    inputs = summary.get("inputs") if isinstance(summary, dict) else None
    if not isinstance(inputs, dict) or not inputs.get("bags") or not inputs.get("config"):
        raise MapError(
            f"{summary_path} records no bags and configuration (inputs): map a folder "
            "written by hydronav reconstruct or batch"
        )
    check_extra()
    config = load_config(Path(inputs["config"]))
    bags = tuple(Path(b) for b in inputs["bags"])
    mission = read_mission(list(bags), config)
    trajectory = read_trajectory_csv(
        run_dir / TRAJECTORY_CSV, estimator=str(summary.get("estimator", "unknown"))
    )
    estimate = replace(trajectory, summary=summary)  # its calibration: the DVL boresight
    seabed, entry = map_into(run_dir, estimate, mission.data, config, options)
    summary["seabed"] = entry
    write_summary(run_dir, summary)
    return MappedRun(seabed, summary, estimate, mission.data, config, bags)
