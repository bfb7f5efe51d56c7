"""``identify_model``: missions with the DVL -> the vehicle's identified hydrodynamic model.

For each mission the smoother runs through the pipeline's registry with the DVL and
without the hydrodynamic model (``use_hydro = False``: the data must not lean on the
configured model being identified; measured: with it, the surge quadratic damping came out
10 of its sigmas off on a recording with a known truth, without it 1), at its keyframes.
Its velocity, attitude and the gyro become a :class:`~smoother.identify.series.MissionSeries`,
and every mission's impulse balance goes into one fit
(:func:`smoother.identify.fit.fit_model`). Then the configured and the identified model
are replayed open loop against the DVL of every mission and every held-out one
(:mod:`smoother.identify.replay`).
"""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import Config, Vehicle
from smoother.estimate import Estimate, EstimatorOptions
from smoother.identify import CURRENT_KNOT_S, WINDOW_S
from smoother.identify.balance import ImpulseBalance
from smoother.identify.fit import Fit, fit_model
from smoother.identify.parameters import Parameter, model_parameters, with_parameters
from smoother.identify.replay import Replay, replay_against_dvl
from smoother.identify.series import mission_series
from smoother.pipeline.registry import run_estimator
from smoother.progress import Progress
from smoother.streams import SensorData
from smoother.vehicle import HydrodynamicModel

FloatArray = NDArray[np.float64]

#: The estimator whose smoothed trajectory is the data.
ESTIMATOR = "isam2"


@dataclass(frozen=True)
class MissionReplays:
    """One mission's open-loop replays: by the configured and by the identified model."""

    source: str
    held_out: bool
    configured: Replay
    identified: Replay


@dataclass(frozen=True)
class Identification:
    """What :func:`identify_model` found: the input and the identified configuration, the
    fit, the window residuals of the configured model (with the smoother's current) per
    mission, the replays, the missions used and held out, and when."""

    config: Config
    identified: Config
    fit: Fit
    configured_residuals: tuple[FloatArray, ...]
    replays: tuple[MissionReplays, ...]
    missions: tuple[str, ...]
    held_out: tuple[str, ...]
    created_utc: str


def identify_model(
    missions: Sequence[SensorData],
    config: Config,
    *,
    held_out: Sequence[SensorData] = (),
    window_s: float = WINDOW_S,
    current_knot_s: float = CURRENT_KNOT_S,
    progress: Progress | None = None,
) -> Identification:
    """Identify the hydrodynamic model of ``config``'s vehicle from ``missions`` (module doc).

    Every mission needs the DVL and the thruster inputs (else an
    :class:`~smoother.errors.EstimationError` names the mission and what is missing).
    """
    progress = progress or Progress(enabled=False)
    options = EstimatorOptions(use_hydro=False, output_rate_hz=None)

    def smoothed(data: SensorData) -> Estimate:
        with progress.labelled(data.source):
            return run_estimator(data, config, ESTIMATOR, options, progress=progress)

    estimates = [smoothed(data) for data in missions]
    balances = [
        ImpulseBalance(
            mission_series(data, config, estimate, window_s=window_s),
            config.vehicle,
            current_knot_s=current_knot_s,
        )
        for data, estimate in zip(missions, estimates, strict=True)
    ]
    progress.stage("identify")
    parameters = model_parameters(config.vehicle)
    fit = fit_model(balances, config.vehicle, parameters)
    identified = replace(config, vehicle=_rounded(config.vehicle, parameters, fit))
    configured = HydrodynamicModel(config.vehicle)
    configured_residuals = tuple(b.residuals(configured, b.nuisance_prior_mean) for b in balances)
    held_estimates = [smoothed(data) for data in held_out]
    progress.stage("replay", total=len(missions) + len(held_out))
    replays = []
    for data, estimate, held in [
        *((d, e, False) for d, e in zip(missions, estimates, strict=True)),
        *((d, e, True) for d, e in zip(held_out, held_estimates, strict=True)),
    ]:
        replays.append(
            MissionReplays(
                source=data.source,
                held_out=held,
                configured=replay_against_dvl(config.vehicle, data, config, estimate),
                identified=replay_against_dvl(identified.vehicle, data, identified, estimate),
            )
        )
        progress.advance()
    return Identification(
        config=config,
        identified=identified,
        fit=fit,
        configured_residuals=configured_residuals,
        replays=tuple(replays),
        missions=tuple(d.source for d in missions),
        held_out=tuple(d.source for d in held_out),
        created_utc=dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
    )


def _rounded(vehicle: Vehicle, parameters: Sequence[Parameter], fit: Fit) -> Vehicle:
    """``vehicle`` with the fit's values, each to a tenth of its sigma's second digit."""
    values = []
    for e in fit.estimates:
        sigma = e.sigma
        places = (
            None
            if not (math.isfinite(sigma) and sigma > 0.0)
            else 2 - math.floor(math.log10(sigma))
        )
        values.append(e.value if places is None else round(e.value, places) + 0.0)
    return with_parameters(vehicle, parameters, np.array(values))
