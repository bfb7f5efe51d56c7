"""The smoother's online DVL boresight against the truth (docs/results.md, run by hand).

    .venv/bin/python scripts/boresight_results.py --seeds 1 2 3 [--scenarios survey identification]
        [--calibrate-on identification] [--accel-bias-scale 0.1]

Simulates the scenarios (default: the 30 min survey and the lake transect) with the DVL
mounted rotated from its configured mounting (the simulator's ``dvl_rotation_rpy_deg``
quirk, on top of its own 0.1 deg misalignment), runs the smoother with the configured
mounting and the boresight on (``calibrate_dvl_boresight``, off by default) and prints,
per run,
the true boresight ``B = R_b_dvl,configured^T R_b_dvl,true`` (scenario.json), the estimate
(calibration ``dvl_boresight``), the angle between them and the estimate's 1-sigma (about
the DVL's axes), and the error and 1-sigma about the body's axes (``sigma_body_deg``).

``--accel-bias-scale k`` simulates and configures an accelerometer whose turn-on bias
sigma and bias random walk are ``k`` times the vehicle's: a tilt of the body against
gravity differs from one of the accelerometer in its bias (``delta theta = b / g``), and
this tells whether that is what limits the boresight's roll and pitch (it is not:
docs/results.md, "Online DVL boresight"). ``--calibrate-on SCENARIO`` first runs
SCENARIO (same seed and rotation; e.g. ``identification``, a 240 s calibration pattern)
and starts each run's smoother from its calibration (``reconstruct --calibration``);
with ``--map-calibration`` that run has the A50's beam ranges, its DVL head is turned (the
beams with it) and its boresight is updated with the tilt its crossings show
(``reconstruct --map``; e.g. ``--calibrate-on seabed-survey``, lines and cross lines).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from smoother.bag import read_mission
from smoother.bag.dvl_mounting import rotation_error_deg
from smoother.calibration import ModelCalibration
from smoother.config.loader import load_config
from smoother.config.model import Config
from smoother.estimate import EstimatorOptions
from smoother.graph.estimator import smoothed_estimate
from smoother.graph.options import SmootherOptions, with_model_calibration
from smoother.graph.run import run_isam2
from smoother.mapping.seabed_map import build_map
from smoother.pipeline.seabed import with_beam_tilt
from smoother.rotations import R_to_rpy, rpy_to_R, so3_log
from smoother.simulate import DvlMessage
from smoother.simulate.mission import default_config
from smoother.simulate.options import Quirks
from smoother.simulate.recording import write_mission
from smoother.simulate.scenarios import SCENARIOS as SIMULATED

ROTATIONS_DEG: tuple[tuple[float, float, float], ...] = ((0.0, 0.0, 2.0), (1.0, -1.0, 2.0))
SCENARIOS = ("survey", "lake-transect")
#: The survey is cut to 30 min; the others run their whole plan.
DURATIONS_S = {"survey": 1800.0}


def _R(rpy_deg: Sequence[float]) -> np.ndarray:
    return rpy_to_R(*np.radians(rpy_deg))


def scaled_accel_bias(scenario: str, scale: float) -> Config:
    """The scenario vehicle's configuration with the accelerometer's turn-on bias sigma and
    bias random walk times ``scale``."""
    config = default_config(SIMULATED[scenario].vehicle)
    imu = dataclasses.replace(
        config.sensors.imu,
        accel_bias_sigma=config.sensors.imu.accel_bias_sigma * scale,
        accel_bias_random_walk=config.sensors.imu.accel_bias_random_walk * scale,
    )
    return dataclasses.replace(config, sensors=dataclasses.replace(config.sensors, imu=imu))


def smooth(
    scenario: str,
    seed: int,
    rotation: tuple[float, float, float],
    accel_bias_scale: float = 1.0,
    calibration: ModelCalibration | None = None,
    *,
    mapped: bool = False,
) -> tuple[dict[str, Any], Config, dict[str, Any]]:
    """The smoother's calibration (boresight on), the configuration and scenario.json's
    ``dvl`` entry of the scenario simulated with the DVL turned by ``rotation``; the
    smoother starts from ``calibration`` where given (``--calibration``). ``mapped``: the
    DVL's head is turned (its beams with it), the recording has the A50's beam ranges and
    the boresight is updated with the tilt its crossings show (``reconstruct --map``)."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "sim"
        quirks = Quirks(dvl_rotation_rpy_deg=rotation, dvl_head_rotated=mapped)
        base = None if accel_bias_scale == 1.0 else scaled_accel_bias(scenario, accel_bias_scale)
        duration_s = DURATIONS_S.get(scenario)
        write_mission(
            folder,
            scenario,
            seed=seed,
            duration_s=duration_s,
            quirks=quirks,
            config=base,
            dvl_message=DvlMessage.A50 if mapped else None,
        )
        config = load_config(folder / "config.toml")
        data = read_mission([folder / "mission"], config).data
        options = SmootherOptions(calibrate_dvl_boresight=True)
        if calibration is not None:
            options = with_model_calibration(options, calibration)
        result = run_isam2(data, config, options)
        info = json.loads((folder / "scenario.json").read_text())["dvl"]
    if not mapped:
        return result.summary["calibration"], config, info
    estimate = smoothed_estimate(result, EstimatorOptions())
    seabed = build_map(estimate, data, config)
    updated = with_beam_tilt(estimate, seabed, config, options.boresight_prior())
    return dict(updated.summary["calibration"]), config, info


def run(
    scenario: str,
    seed: int,
    rotation: tuple[float, float, float],
    accel_bias_scale: float = 1.0,
    calibrate_on: str | None = None,
    *,
    mapped: bool = False,
) -> str:
    """The table's row of one scenario, seed and rotation; ``calibrate_on``: the scenario
    whose run (same seed and rotation) the smoother starts from."""
    calibration = None
    if calibrate_on is not None:
        content, _, _ = smooth(calibrate_on, seed, rotation, accel_bias_scale, mapped=mapped)
        calibration = ModelCalibration.from_mapping(content, source=calibrate_on)
    summary, config, info = smooth(scenario, seed, rotation, accel_bias_scale, calibration)
    assert config.sensors.dvl is not None
    R_configured = config.sensors.dvl.mounting.R_b_s
    R_true = _R(info["true_mounting_rpy_deg"])
    boresight = summary["dvl_boresight"]
    R_est = R_configured @ _R(boresight["rpy_deg"])
    error_b = so3_log(R_true @ R_est.T)  # R_true = Exp(e_b) R_est, about the body axes
    true_rpy = np.degrees(R_to_rpy(R_configured.T @ R_true))
    cells = [
        scenario,
        str(seed),
        _fmt(rotation),
        _fmt(true_rpy),
        _fmt(boresight["rpy_deg"]),
        f"{rotation_error_deg(R_est, R_true):.3f}",
        _fmt(boresight["sigma_deg"]),
        _fmt(np.degrees(error_b)),
        _fmt(boresight["sigma_body_deg"]),
    ]
    return "| " + " | ".join(cells) + " |"


def _fmt(values: Sequence[float] | np.ndarray) -> str:
    return "[" + ", ".join(f"{float(v):.2f}" for v in values) + "]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--accel-bias-scale", type=float, default=1.0)
    parser.add_argument("--calibrate-on", choices=sorted(SIMULATED), default=None)
    parser.add_argument("--map-calibration", action="store_true")
    parser.add_argument("--scenarios", nargs="+", choices=sorted(SIMULATED), default=SCENARIOS)
    args = parser.parse_args()
    print(
        "| scenario | seed | applied rpy (deg) | true boresight rpy (deg) | estimated rpy (deg) "
        "| error (deg) | 1-sigma (deg) | error about body x, y, z (deg) "
        "| 1-sigma about body x, y, z (deg) |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for scenario in args.scenarios:
        for seed in args.seeds:
            for rotation in ROTATIONS_DEG:
                row = run(
                    scenario,
                    seed,
                    rotation,
                    args.accel_bias_scale,
                    args.calibrate_on,
                    mapped=args.map_calibration,
                )
                print(row, flush=True)


if __name__ == "__main__":
    main()
