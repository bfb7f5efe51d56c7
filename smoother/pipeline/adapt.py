"""Noise adapted to the recording (``reconstruct --adapt-noise``): a few rounds of
variance-component estimation around any registered estimator.

Round ``k`` runs the estimator with the configured noise times the scales found so far,
measures how far the noise still is off (:func:`smoother.evaluation.noise.noise_scales`:
the IMU's from its own samples, the DVL's, magnetometer's and depth sensor's from the
run's residual NIS) and multiplies the scales by that; it stops when no scale changes by
more than :data:`CONVERGED` or after :data:`MAX_ROUNDS` re-runs. The result is the last
run, its (scaled) inputs, the scales (in ``summary.json`` and, for the smoother, in
``calibration.json`` as ``noise_scales``) and the number of runs.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace

from smoother.calibration import CALIBRATION_JSON
from smoother.config.model import Config
from smoother.estimate import Estimate, EstimatorOptions
from smoother.evaluation.noise import NoiseScales, noise_scales, scaled_inputs
from smoother.pipeline.registry import run_estimator
from smoother.progress import Progress
from smoother.streams import SensorData

#: Re-runs at most after the first run.
MAX_ROUNDS = 3
#: A round whose scales all change by less than this factor ends the iteration.
CONVERGED = 1.1


@dataclass(frozen=True)
class AdaptedRun:
    """The last run with adapted noise, the inputs it used, the scales and the runs made."""

    estimate: Estimate
    data: SensorData
    config: Config
    scales: NoiseScales
    runs: int


def estimate_with_adapted_noise(
    data: SensorData,
    config: Config,
    estimator: str,
    options: EstimatorOptions,
    *,
    progress: Progress | None = None,
) -> AdaptedRun:
    """Run ``estimator`` with the noise scaled until it fits the recording (module doc)."""
    total = NoiseScales()
    run_data, run_config = data, config
    estimate = run_estimator(run_data, run_config, estimator, options, progress=progress)
    runs = 1
    while runs <= MAX_ROUNDS:
        step = noise_scales(estimate, data.imu, run_config)
        if step.largest_change(NoiseScales()) < CONVERGED:
            break
        total = step.times(total)
        run_data, run_config = scaled_inputs(data, config, total)
        estimate = run_estimator(run_data, run_config, estimator, options, progress=progress)
        runs += 1
    return AdaptedRun(_with_scales(estimate, total), run_data, run_config, total, runs)


def _with_scales(estimate: Estimate, scales: NoiseScales) -> Estimate:
    """``estimate`` with ``noise_scales`` added to its ``calibration.json`` (if it has one)."""
    text = estimate.files.get(CALIBRATION_JSON)
    if text is None:
        return estimate
    calibration = {**json.loads(text), "noise_scales": scales.to_json()}
    dumped = json.dumps(calibration, indent=2, sort_keys=True)
    return replace(estimate, files={**estimate.files, CALIBRATION_JSON: dumped})
