"""The smoother as a registered estimator (:data:`smoother.pipeline.registry.ESTIMATORS`).

``isam2`` maps the shared :class:`~smoother.estimate.EstimatorOptions` onto
:class:`~smoother.graph.options.SmootherOptions` (the DVL and the
hydrodynamic model are on unless switched off; the smoother always estimates
the IMU biases, so ``extended`` changes nothing; the output is the keyframes,
at most ``output_rate_hz``; ``model_calibration`` sets the model scales the
smoother starts from, :func:`smoother.graph.options.with_model_calibration`)
and returns the smoothed estimate with the run's summary and, as
``Estimate.files``, the smoother's other files (causal estimate, current,
residuals, calibration: :func:`smoother.graph.outputs.smoother_files`).
"""

from __future__ import annotations

from dataclasses import replace

from smoother.config.model import Config
from smoother.estimate import Estimate, EstimatorOptions
from smoother.graph.options import SmootherOptions, with_model_calibration
from smoother.graph.outputs import smoother_files
from smoother.graph.run import SmootherResult, run_isam2
from smoother.progress import Progress
from smoother.streams import SensorData


def smoother_options(options: EstimatorOptions, config: Config) -> SmootherOptions:
    """The smoother options that honour ``options``, on top of the configuration's
    ``[smoother]`` tuning (defaults elsewhere)."""
    chosen = SmootherOptions(
        **config.tuning.smoother,
        use_dvl=True if options.use_dvl is None else options.use_dvl,
        use_hydro=True if options.use_hydro is None else options.use_hydro,
        use_mag=options.use_mag,
        dvl_outages_s=options.dvl_outages_s,
    )
    if options.model_calibration is None:
        return chosen
    return with_model_calibration(chosen, options.model_calibration)


def isam2(
    data: SensorData,
    config: Config,
    options: EstimatorOptions,
    *,
    progress: Progress | None = None,
) -> Estimate:
    """Smooth the mission with :func:`smoother.graph.run.run_isam2` (module docstring)."""
    return smoothed_estimate(
        run_isam2(data, config, smoother_options(options, config), progress=progress), options
    )


def smoothed_estimate(result: SmootherResult, options: EstimatorOptions) -> Estimate:
    """The estimate ``isam2`` returns for ``result``: the keyframes (at most
    ``options.output_rate_hz``) with the run's summary and the smoother's other files."""
    smoothed = result.smoothed
    if options.output_rate_hz is not None:
        smoothed = smoothed.decimated(options.output_rate_hz)
    return replace(smoothed, summary=result.summary, files=smoother_files(result))
