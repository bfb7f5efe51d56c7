"""The DVL's tilt from its beams at the crossings against the truth (docs/results.md, run
by hand).

    .venv/bin/python scripts/beam_tilt_results.py --seeds 1 2 3 [--scenario seabed-survey]
        [--no-boresight]

Simulates the scenario (default: the 900 s ``seabed-survey``, twelve crossings of north-south
lines and east-west cross lines, A50 message with beam ranges) with the DVL's head mounted
rotated from its configured mounting (the simulator's ``dvl_rotation_rpy_deg`` with
``dvl_head_rotated``: the beams turn with the velocity frame, on top of its own 0.1 deg
misalignment), runs the smoother with the configured mounting (the online boresight on
unless ``--no-boresight``), maps the seabed with the beams' tilt (the default) and without,
and prints per run: the error about the body's x and y axes of the mounting the velocities
gave (the boresight, or the configured mounting), of the tilt from the beams
(``seabed.dvl_tilt``) and of the updated boresight (``calibration.dvl_boresight`` after
:func:`~smoother.pipeline.seabed.with_beam_tilt`), each with its 1-sigma, the crossings
used, and the crossover check's height RMS and robust spread without and with the tilt.
Errors are ``e_b`` with ``R_b_dvl,true = Exp(e_b) R_b_dvl,estimated``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from smoother.bag import read_mission
from smoother.config.loader import load_config
from smoother.config.model import Config
from smoother.estimate import EstimatorOptions
from smoother.graph.estimator import isam2, smoother_options
from smoother.mapping.seabed_map import MapOptions, build_map, crossover_summary
from smoother.pipeline.seabed import with_beam_tilt
from smoother.rotations import rpy_to_R, so3_exp, so3_log
from smoother.simulate import DvlMessage
from smoother.simulate.options import Quirks
from smoother.simulate.recording import write_mission

ROTATIONS_DEG: tuple[tuple[float, float, float], ...] = (
    (0.0, 0.0, 0.0),
    (1.0, 0.0, 0.0),
    (1.0, -1.0, 2.0),
)


def _R(rpy_deg: Sequence[float]) -> np.ndarray:
    return rpy_to_R(*np.radians(rpy_deg))


def _with_boresight(config: Config) -> Config:
    smoother = {**config.tuning.smoother, "calibrate_dvl_boresight": True}
    return dataclasses.replace(config, tuning=dataclasses.replace(config.tuning, smoother=smoother))


def _error_b(R_true: np.ndarray, R_est: np.ndarray) -> np.ndarray:
    """``e_b`` (deg) with ``R_true = Exp(e_b) R_est``, about the body axes."""
    return np.degrees(so3_log(R_true @ R_est.T))


def run(scenario: str, seed: int, rotation: tuple[float, float, float], boresight: bool) -> str:
    """The table's row of one run (module docstring)."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "sim"
        quirks = Quirks(dvl_rotation_rpy_deg=rotation, dvl_head_rotated=True)
        write_mission(folder, scenario, seed=seed, quirks=quirks, dvl_message=DvlMessage.A50)
        config = load_config(folder / "config.toml")
        if boresight:
            config = _with_boresight(config)
        data = read_mission([folder / "mission"], config).data
        info: dict[str, Any] = json.loads((folder / "scenario.json").read_text())["dvl"]
    estimate = isam2(data, config, EstimatorOptions())
    plain = build_map(estimate, data, config, MapOptions(tilt=False))
    tilted = build_map(estimate, data, config)
    prior = smoother_options(EstimatorOptions(), config).boresight_prior()
    updated = with_beam_tilt(estimate, tilted, config, prior)
    assert config.sensors.dvl is not None and tilted.tilt is not None
    R_configured = config.sensors.dvl.mounting.R_b_s
    R_true = _R(info["true_mounting_rpy_deg"])

    def mounting(summary: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        entry = summary.get("calibration", {}).get("dvl_boresight")
        if entry is None:
            return R_configured, np.full(3, np.nan)
        return R_configured @ _R(entry["rpy_deg"]), np.asarray(entry["sigma_body_deg"])

    R_velocities, sigma_velocities = mounting(estimate.summary)
    R_updated, sigma_updated = mounting(updated.summary)
    tilt = tilted.tilt
    e_beams = _error_b(R_true, so3_exp(np.r_[tilt.theta_b, 0.0]) @ R_velocities)
    sigma_beams = np.degrees(tilt.residual.sigma_b)
    before, after = crossover_summary(plain.crossings), crossover_summary(tilted.crossings)
    cells = [
        scenario,
        str(seed),
        _fmt(rotation),
        _fmt(_error_b(R_true, R_velocities)[:2]) + " / " + _fmt(sigma_velocities[:2]),
        _fmt(e_beams[:2]) + " / " + _fmt(sigma_beams),
        _fmt(_error_b(R_true, R_updated)) + " / " + _fmt(sigma_updated),
        f"{tilt.residual.crossings} of {len(tilted.crossings)}",
        f"{before['height_rms_m']:.3f} / {after['height_rms_m']:.3f}",
        f"{before['height_robust_spread_m']:.3f} / {after['height_robust_spread_m']:.3f}",
    ]
    return "| " + " | ".join(cells) + " |"


def _fmt(values: Sequence[float] | np.ndarray) -> str:
    return "[" + ", ".join(f"{float(v):.3f}" for v in values) + "]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--scenario", default="seabed-survey")
    parser.add_argument("--no-boresight", action="store_true")
    args = parser.parse_args()
    print(
        "| scenario | seed | head rotated rpy (deg) | velocities: error about body x, y / "
        "1-sigma (deg) | beams: error / 1-sigma (deg) | updated boresight: error about "
        "body x, y, z / 1-sigma (deg) | crossings used | crossover height RMS without / "
        "with (m) | robust spread without / with (m) |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for seed in args.seeds:
        for rotation in ROTATIONS_DEG:
            print(run(args.scenario, seed, rotation, not args.no_boresight), flush=True)


if __name__ == "__main__":
    main()
