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

:func:`with_beam_tilt` updates a smoother's DVL boresight with the tilt the map's beams
showed at the crossings (:mod:`smoother.mapping.beam_tilt`), where that is determined to
``MAX_APPLIED_SIGMA_DEG``: ``calibration.dvl_boresight`` of the summary and of
``calibration.json`` becomes the update (:meth:`BoresightPrior.with_beam_tilt`; without a
boresight of the smoother, the configured mounting with ``dvl_boresight_prior_sigma`` per
axis is the prior), with the smoother's own estimate in ``from_velocities`` and the tilt
in ``beam_tilt``. The velocities see the pitch and yaw of the DVL, its beams its roll and
pitch: a later mission's ``--calibration`` starts from all three. A boresight updated
so once (mapped again with ``hydronav map``) is not updated again with the same beams.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from smoother.calibration import (
    BORESIGHT_BODY_AXES,
    BORESIGHT_FRAME,
    CALIBRATION_JSON,
    BoresightPrior,
    boresight_cov_body,
)
from smoother.config.model import Config
from smoother.errors import MapError
from smoother.estimate import (
    SUMMARY_JSON,
    TRAJECTORY_CSV,
    Estimate,
    EstimatorOptions,
    read_trajectory_csv,
    write_summary,
)
from smoother.mapping.beam_tilt import DETERMINED_TILT
from smoother.mapping.files import require
from smoother.mapping.seabed_map import (
    MAX_APPLIED_SIGMA_DEG,
    MapOptions,
    SeabedMap,
    build_map,
    write_map,
)
from smoother.output import write_text_atomic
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


def with_beam_tilt(
    estimate: Estimate, seabed: SeabedMap, config: Config, prior: BoresightPrior
) -> Estimate:
    """``estimate`` with its DVL boresight updated by the map's beam tilt (module
    docstring), from ``prior`` (the smoother's options' boresight prior) where the smoother
    estimated none; unchanged without a ``calibration.json`` (not the smoother), a DVL, or
    a tilt determined well enough."""
    text = estimate.files.get(CALIBRATION_JSON)
    tilt = seabed.tilt
    dvl = config.sensors.dvl
    if text is None or tilt is None or dvl is None or tilt.residual.status != DETERMINED_TILT:
        return estimate
    if float(np.max(np.degrees(tilt.residual.sigma_b))) > MAX_APPLIED_SIGMA_DEG:
        return estimate
    calibration = json.loads(text)
    velocities = calibration.get("dvl_boresight")
    if isinstance(velocities, Mapping) and "beam_tilt" in velocities:
        return estimate  # updated by an earlier map: its beams are in it already
    if velocities is not None:
        prior = BoresightPrior.from_mapping(velocities, source=CALIBRATION_JSON)
    R_configured = np.asarray(dvl.mounting.R_b_s, dtype=float)
    updated = prior.with_beam_tilt(R_configured, tilt.theta_b, tilt.residual.cov)
    cov = np.asarray(updated.cov_rad2, dtype=float)
    R_b_dvl = R_configured @ updated.rotation()
    entry = {
        **(velocities or {}),
        "rpy_deg": list(updated.rpy_deg),
        "covariance_rad2": cov.tolist(),
        "sigma_deg": np.degrees(np.sqrt(np.diag(cov))).tolist(),
        "sigma_body_deg": np.degrees(np.sqrt(np.diag(boresight_cov_body(R_b_dvl, cov)))).tolist(),
        "frame": BORESIGHT_FRAME,
        "sigma_body_frame": BORESIGHT_BODY_AXES,
        "from_velocities": velocities,
        "beam_tilt": tilt.to_json(),
    }
    calibration["dvl_boresight"] = entry
    summary_calibration = {
        **dict(estimate.summary.get("calibration") or {}),
        "dvl_boresight": entry,
    }
    return replace(
        estimate,
        summary={**estimate.summary, "calibration": summary_calibration},
        files={
            **estimate.files,
            CALIBRATION_JSON: json.dumps(calibration, indent=2, sort_keys=True),
        },
    )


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
    from smoother.graph.estimator import smoother_options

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
    calibration_path = run_dir / CALIBRATION_JSON
    files = {}
    if calibration_path.is_file():
        files[CALIBRATION_JSON] = calibration_path.read_text(encoding="utf-8")
    # its calibration: the DVL boresight
    estimate = replace(trajectory, summary=summary, files=files)
    seabed, entry = map_into(run_dir, estimate, mission.data, config, options)
    prior = smoother_options(EstimatorOptions(), config).boresight_prior()
    estimate = with_beam_tilt(estimate, seabed, config, prior)
    summary = {**estimate.summary, "seabed": entry}
    if CALIBRATION_JSON in estimate.files and estimate.files != files:
        write_text_atomic(calibration_path, estimate.files[CALIBRATION_JSON])
    write_summary(run_dir, summary)
    return MappedRun(seabed, summary, estimate, mission.data, config, bags)
