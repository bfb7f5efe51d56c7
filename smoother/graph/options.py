"""Options of the factor-graph smoother (:func:`smoother.graph.run.run_isam2`).

Every number has its unit in the field name's docstring below; defaults are
tuned for a Falcon-class ROV with an MTi-class IMU, an 8 Hz DVL and a 10 Hz
depth sensor (docs/smoother.md explains each choice). The numeric and boolean
fields, except the sensor switches ``use_*``, are the keys of the configuration's
``[smoother]`` table (:data:`smoother.config.tuning.SMOOTHER_TUNING`, which declares
their ranges and the relations between them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import Enum

from factors.noise import RobustSpec
from smoother.calibration import AxisScales, BoresightPrior, ModelCalibration
from smoother.config.tuning import SMOOTHER_TUNING
from smoother.errors import ConfigError


class MagFactor(Enum):
    """How the magnetometer enters the graph (:mod:`factors.heading`)."""

    DIRECTION = "direction"  # the 3-D field direction: yaw, and roll/pitch through the dip
    YAW = "yaw"  # tilt-compensated yaw only (for a magnetometer whose dip is disturbed)


#: The identified model as it is: scales 1, prior sigmas ``model_scale_prior_sigma``.
IDENTIFIED_MODEL = AxisScales(scales=(1.0, 1.0), sigmas=None)


@dataclass(frozen=True)
class SmootherOptions:
    """Keyframes, sensor selection, noise floors, kernels, calibration, priors and solver.

    Keyframes:
      ``keyframe_max_interval_s`` (s): the longest gap between keyframes; where
      valid DVL reports are missing keyframes are added at (at least) this rate.
      ``keyframe_min_interval_s`` (s): a DVL report closer than this to the
      previous keyframe is not used: with an 8 Hz DVL the default keeps every
      other report, halving the keyframes (and the cost) for a small loss of
      DVL information.

    Sensors: ``use_dvl``, ``use_hydro`` (thruster-driven surge/sway model),
    ``use_mag``, ``use_depth``; ``mag_factor`` (:class:`MagFactor`);
    ``dvl_outages_s``: (start, end) seconds from the mission start during
    which DVL reports are ignored (simulated outages);
    ``hydro_sway``: also apply the model along the body y axis.

    Noise (per measurement, measurement units; the configured sensor sigma is
    used when it is larger than the floor):
      ``angular_acceleration_window_s`` (s): the centred gyro difference that
      removes the accelerometer's Euler lever-arm term;
      ``dvl_sigma_floor`` (m/s), ``heading_sigma_floor`` (rad, per axis of the
      magnetometer factor),
      ``depth_sigma_floor`` (m); ``mag_window_s`` (s): magnetometer samples
      within half this window of a keyframe are averaged into its heading;
      ``ahrs_sigma_floor`` (rad, per axis of the AHRS factor), ``ahrs_window_s`` (s):
      the same for AHRS reports (:mod:`smoother.graph.ahrs`);
      ``model_interval_s`` (s): the shortest span of one model factor;
      ``model_step_s`` (s): the model integrates thrust averaged over sub-steps
      of at most this length, one RK4 step each;
      ``surge_process_noise``, ``sway_process_noise`` (m/s/sqrt(s)): the model's
      speed-prediction error density (sigma = q sqrt(dt) per span);
      ``current_random_walk`` (m/s/sqrt(s)), ``current_prior_sigma`` (m/s,
      horizontal, at the first keyframe), ``current_vertical_sigma`` (m/s, the
      vertical current pinned near zero at every keyframe),
      ``current_sigma_without_dvl`` (m/s): with no DVL report at all the
      current is unobservable and held constant at zero with this sigma.
      Robust kernels: ``dvl_robust``, ``heading_robust``.

    Calibration: ``calibrate_model`` (estimate the drag and thrust scales of the
    surge and sway models, with ``model_scale_prior_sigma``, when DVL reports
    exist), ``surge_model``, ``sway_model`` (:class:`AxisScales`: ``scales =
    (drag_scale, thrust_scale)``, the prior mean when calibrating and the values
    used otherwise, and ``sigmas``, their prior sigmas when calibrating, ``None``
    for ``model_scale_prior_sigma``; e.g. from the ``calibration.json`` of an
    earlier mission, :func:`with_model_calibration`),
    ``calibrate_dvl_scale`` (prior 0 with ``dvl_scale_prior_sigma``),
    ``calibrate_dvl_boresight`` (a small rotation of the DVL against its configured
    mounting, prior identity with ``dvl_boresight_prior_sigma`` rad per axis, or
    ``dvl_boresight_prior``, an earlier mission's estimate and covariance:
    :func:`with_model_calibration`).

    Priors at the first keyframe: ``initial_position_sigma`` (m, horizontal;
    the origin), ``initial_roll_pitch_sigma``, ``initial_yaw_sigma`` (rad),
    ``initial_velocity_sigma`` (m/s, used when no DVL report starts the
    mission), ``alignment_window_s`` (s of IMU/magnetometer averaged for the
    initial attitude).

    Solver: ``lag_s`` (s, the fixed-lag window of the causal pass),
    ``relinearize_threshold`` (tangent-space units), ``relinearize_skip``,
    ``batch_max_iterations``, ``batch_relative_tolerance`` (relative decrease
    of the total error that stops the full smoothing pass),
    ``compute_marginals`` (smoothed covariances), ``causal_covariance`` (iSAM2's
    marginal of each newest keyframe), ``max_imu_gap_s`` (s; a longer gap in the IMU stream
    is an error), ``outlier_threshold`` (whitened residual norm, sigmas, above
    which a report is flagged as an outlier in the residual files).
    """

    keyframe_max_interval_s: float = 0.5
    keyframe_min_interval_s: float = 0.2

    use_dvl: bool = True
    use_hydro: bool = True
    use_mag: bool = True
    use_depth: bool = True
    mag_factor: MagFactor = MagFactor.DIRECTION
    hydro_sway: bool = True
    dvl_outages_s: tuple[tuple[float, float], ...] = ()

    angular_acceleration_window_s: float = 0.1
    dvl_sigma_floor: float = 0.005
    heading_sigma_floor: float = 0.002
    depth_sigma_floor: float = 0.005
    mag_window_s: float = 0.2
    ahrs_sigma_floor: float = 0.002
    ahrs_window_s: float = 0.2
    model_interval_s: float = 1.0
    model_step_s: float = 0.2
    surge_process_noise: float = 0.01
    sway_process_noise: float = 0.01
    current_random_walk: float = 1.0e-3
    current_prior_sigma: float = 0.5
    current_vertical_sigma: float = 1.0e-3
    current_sigma_without_dvl: float = 0.02
    dvl_robust: RobustSpec = field(default_factory=RobustSpec.huber)
    heading_robust: RobustSpec = field(default_factory=RobustSpec.none)

    calibrate_model: bool = True
    surge_model: AxisScales = IDENTIFIED_MODEL
    sway_model: AxisScales = IDENTIFIED_MODEL
    model_scale_prior_sigma: float = 0.3
    calibrate_dvl_scale: bool = True
    dvl_scale_prior_sigma: float = 0.003
    calibrate_dvl_boresight: bool = False
    dvl_boresight_prior_sigma: float = math.radians(2.0)
    dvl_boresight_prior: BoresightPrior | None = None

    initial_position_sigma: float = 0.01
    initial_roll_pitch_sigma: float = math.radians(2.0)
    initial_yaw_sigma: float = math.radians(5.0)
    initial_velocity_sigma: float = 0.5
    alignment_window_s: float = 1.0

    lag_s: float = 5.0
    relinearize_threshold: float = 0.05
    relinearize_skip: int = 1
    batch_max_iterations: int = 20
    batch_relative_tolerance: float = 1.0e-5
    compute_marginals: bool = True
    causal_covariance: bool = True
    max_imu_gap_s: float = 1.0
    outlier_threshold: float = 4.0

    def __post_init__(self) -> None:
        # the ranges and relations the [smoother] table declares
        SMOOTHER_TUNING.check({s.name: getattr(self, s.name) for s in SMOOTHER_TUNING.settings})
        if self.relinearize_skip < 1 or self.batch_max_iterations < 1:
            raise ConfigError(
                "smoother options relinearize_skip and batch_max_iterations must be >= 1"
            )
        for name in ("surge_model", "sway_model"):
            model: AxisScales = getattr(self, name)
            for part, values in (("scales", model.scales), ("sigmas", model.sigmas)):
                if values is None:
                    continue
                if len(values) != 2 or not all(math.isfinite(v) and v > 0.0 for v in values):
                    raise ConfigError(
                        f"smoother option {name}.{part} must be (drag_scale, thrust_scale) "
                        f"values, both positive, got {values}"
                    )
        for start, end in self.dvl_outages_s:
            if not (math.isfinite(start) and math.isfinite(end) and 0.0 <= start < end):
                raise ConfigError(
                    f"DVL outage {start}:{end} s: give START:END seconds from the mission start "
                    "with 0 <= START < END"
                )

    def boresight_prior(self) -> BoresightPrior:
        """The DVL boresight's prior: ``dvl_boresight_prior`` (an earlier mission's), its
        covariance ``dvl_boresight_prior_sigma^2`` per axis where it has none; without one,
        the identity with that sigma."""
        variance = self.dvl_boresight_prior_sigma**2
        isotropic = ((variance, 0.0, 0.0), (0.0, variance, 0.0), (0.0, 0.0, variance))
        prior = self.dvl_boresight_prior or BoresightPrior(rpy_deg=(0.0, 0.0, 0.0), cov_rad2=None)
        return prior if prior.cov_rad2 is not None else replace(prior, cov_rad2=isotropic)


def with_model_calibration(
    options: SmootherOptions, calibration: ModelCalibration
) -> SmootherOptions:
    """``options`` starting from the model scales of an earlier mission's ``calibration.json``.

    Each axis in ``calibration`` sets the scales (the values used, or the prior
    mean when the scales are calibrated) and, when the file has them, their
    sigmas as the prior sigma; axes missing from it keep ``options``' values. A DVL
    boresight in it turns the boresight's estimation on, with the file's value and
    covariance as its prior (without a covariance: ``dvl_boresight_prior_sigma`` about
    the file's value).
    """
    scales = replace(
        options,
        surge_model=calibration.axes.get("surge", options.surge_model),
        sway_model=calibration.axes.get("sway", options.sway_model),
    )
    if calibration.dvl_boresight is None:
        return scales
    return replace(
        scales, calibrate_dvl_boresight=True, dvl_boresight_prior=calibration.dvl_boresight
    )
