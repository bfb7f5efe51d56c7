"""The EKF baselines as estimators: kinematic or hydrodynamic, filtered or RTS-smoothed.

:func:`run_ekf` builds the process model (:mod:`smoother.ekf.kinematic` or
:mod:`smoother.ekf.hydrodynamic`), the measurement noise and the initial state
(:mod:`smoother.ekf.tuning`, :mod:`smoother.ekf.initial`), runs the filter over
the mission (:mod:`smoother.ekf.runner`, with the run's one
:class:`~smoother.ekf.settings.EkfSettings`) and, for the RTS variants, smooths it
(:mod:`smoother.ekf.rts`), returning a :class:`smoother.estimate.Estimate`.

Defaults follow the paper: the kinematic EKF fuses the DVL, the hydrodynamic one
does not (its point is navigating without it) but still logs the DVL's
innovations (``MONITORED``); paper mode has no bias states and no innovation
gating; ``extended`` mode adds the IMU bias states and a chi-square gate at
:data:`EXTENDED_GATE_PROBABILITY`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from smoother.config.model import Config
from smoother.ekf.core import ProcessModel
from smoother.ekf.fins import FinnedHydrodynamicProcess, held_inputs
from smoother.ekf.hydrodynamic import HydrodynamicProcess
from smoother.ekf.initial import FilterState, align
from smoother.ekf.kinematic import KinematicModel
from smoother.ekf.rts import smooth
from smoother.ekf.runner import EkfRunner, ForwardRun, Outputs
from smoother.ekf.settings import EkfSettings, FilterKind
from smoother.ekf.tuning import (
    EkfTuning,
    hydrodynamic_noise,
    kinematic_noise,
    measurement_noise,
)
from smoother.ekf.unaided import with_unaided_growth
from smoother.errors import ConfigError, EstimationError
from smoother.estimate import Estimate, EstimatorOptions
from smoother.heading_source import AHRS, MAGNETOMETER
from smoother.navigable import check_minimum_data
from smoother.progress import Progress
from smoother.streams import SensorData
from smoother.vehicle import HydrodynamicModel

#: Chi-square gate probability of extended mode (a consistent filter rejects 1 in 10^4).
EXTENDED_GATE_PROBABILITY = 0.9999


def build_runner(data: SensorData, config: Config, settings: EkfSettings) -> EkfRunner:
    """The process model, measurement models and epoch plan for ``data``."""
    if len(data.imu) == 0:
        raise EstimationError(f"{data.source}: no IMU samples: the EKFs need the IMU")
    imu = config.sensors.imu
    tuning = settings.tuning
    t0_ns = int(data.imu.t_ns[0])
    tau_b = None
    process: ProcessModel
    if settings.kind is FilterKind.KINEMATIC:
        process = KinematicModel(kinematic_noise(imu, tuning), extended=settings.extended)
    else:
        if data.thrusters is None or len(data.thrusters) == 0:
            raise EstimationError(
                f"{data.source}: the hydrodynamic EKF needs thruster inputs; configure "
                "[topics.thrusters] or use ekf-kinematic"
            )
        model = HydrodynamicModel(config.vehicle)
        process_type = FinnedHydrodynamicProcess if config.vehicle.fins else HydrodynamicProcess
        process = process_type(model, hydrodynamic_noise(imu, tuning), extended=settings.extended)
        tau_b = held_inputs(model, data.thrusters, data.fins)
        # start at the first IMU sample with an input to hold
        first_input = int(data.thrusters.t_ns[0])
        later = data.imu.t_ns[data.imu.t_ns >= first_input]
        if later.shape[0] == 0:
            raise EstimationError(f"{data.source}: no IMU data after the first thruster input")
        t0_ns = int(later[0])
    return EkfRunner(
        process,
        data,
        config,
        measurement_noise(
            config, tuning, angular_acceleration_in_state=process.layout.alpha is not None
        ),
        settings,
        t0_ns=t0_ns,
        tau_b=tau_b,
    )


def initial_state(
    runner: EkfRunner, data: SensorData, config: Config, settings: EkfSettings
) -> FilterState:
    """The given initial state, or the coarse alignment at the runner's start; with the
    held input the hydrodynamic EKF starts from."""
    if settings.initial is not None:
        state = settings.initial
        if state.x.shape != (runner.layout.n,) or state.P.shape != (runner.layout.n,) * 2:
            raise ConfigError(
                f"initial state has {state.x.shape[0]} components, the {settings.name} "
                f"{'extended' if settings.extended else 'paper'}-mode state has {runner.layout.n}"
            )
    else:
        state = align(
            data,
            config,
            runner.layout,
            settings.tuning,
            t0_ns=runner.t0_ns,
            use_dvl=settings.dvl_fused,
            use_mag=settings.use_mag,
            use_ahrs=runner.heading_source == AHRS,
        )
    tau_b = None
    if data.thrusters is not None and settings.kind is FilterKind.HYDRODYNAMIC:
        k = max(int(np.searchsorted(data.thrusters.t_ns, state.t_ns, side="right")) - 1, 0)
        model = HydrodynamicModel(config.vehicle)
        tau_b = held_inputs(model, data.thrusters, data.fins)[k]
    return FilterState(t_ns=state.t_ns, x=state.x.copy(), P=state.P.copy(), tau_b=tau_b)


def run_ekf(
    data: SensorData,
    config: Config,
    settings: EkfSettings,
    *,
    progress: Progress | None = None,
) -> Estimate:
    """Run one EKF (and its RTS smoother when ``settings.smooth``) over a mission."""
    check_minimum_data(data)
    started = time.perf_counter()
    runner = build_runner(data, config, settings)
    initial = initial_state(runner, data, config, settings)
    if progress is not None:
        progress.stage("filter", total=None)
    forward = runner.forward(initial)
    filtered_s = time.perf_counter() - started
    outputs: Outputs = forward.outputs
    smoothed_s = 0.0
    if settings.smooth:
        if progress is not None:
            progress.stage("smooth", total=None)
        outputs = smooth(runner, forward)
        smoothed_s = time.perf_counter() - started - filtered_s
    summary = {
        "estimator": settings.name,
        "filter": settings.kind.value,
        "mode": "extended" if settings.extended else "paper",
        "dvl_fused": settings.dvl_fused,
        "magnetometer_fused": runner.heading_source == MAGNETOMETER,
        "heading_source": runner.heading_source,
        "covariance_form": settings.covariance_form.value,
        "gate_probability": settings.gate_probability,
        "epochs": forward.epochs,
        "filter_time_s": filtered_s,
        "smoother_time_s": smoothed_s,
        "innovations": {
            name: {
                **log.counts(),
                "mean_nis": _mean_or_none(log.nis[log.accepted]),
                "nis_dof": log.nis_dof,
            }
            for name, log in forward.innovations.items()
        },
    }
    return Estimate(
        estimator=settings.name,
        t_ns=outputs.t_ns,
        p_n=outputs.p_n,
        q_nb_wxyz=outputs.q_nb_wxyz,
        v_n=outputs.v_n,
        v_b=outputs.v_b,
        cov_p_n=_honest_position_covariance(outputs, forward, config, settings),
        cov_v_n=outputs.cov_v_n,
        cov_theta_b=outputs.cov_theta_b,
        innovations=forward.innovations,
        summary=summary,
    )


def _honest_position_covariance(
    outputs: Outputs, forward: ForwardRun, config: Config, settings: EkfSettings
) -> np.ndarray:
    """The kinematic filters' position covariance with the IMU's free-inertial growth over
    the intervals without a fused DVL report (:mod:`smoother.ekf.unaided`); the
    hydrodynamic filters' velocity rests on the model, their covariance is their own."""
    if settings.kind is not FilterKind.KINEMATIC:
        return outputs.cov_p_n
    dvl = forward.innovations.get("dvl")
    fixes = dvl.t_ns[dvl.accepted] if dvl is not None else np.empty(0, np.int64)
    imu = config.sensors.imu
    return with_unaided_growth(outputs.t_ns, outputs.cov_p_n, fixes, imu, config.vehicle.gravity)


def _mean_or_none(values: np.ndarray) -> float | None:
    return float(np.mean(values)) if values.size else None


def settings_from_options(
    kind: FilterKind, smooth: bool, options: EstimatorOptions, config: Config
) -> EkfSettings:
    """The EKF settings behind a registry name and the common estimator options, with the
    configuration's ``[ekf]`` tuning."""
    if options.use_hydro is not None and options.use_hydro != (kind is FilterKind.HYDRODYNAMIC):
        other = "ekf-hydro" if options.use_hydro else "ekf-kinematic"
        raise ConfigError(
            f"the {kind.value} EKF {'does not use' if options.use_hydro else 'is built on'} "
            f"the hydrodynamic model: use {other} (or the isam2 estimator) instead"
        )
    return EkfSettings(
        kind=kind,
        extended=options.extended,
        smooth=smooth,
        use_dvl=options.use_dvl,
        use_mag=options.use_mag,
        dvl_outages_s=options.dvl_outages_s,
        gate_probability=EXTENDED_GATE_PROBABILITY if options.extended else None,
        output_rate_hz=options.output_rate_hz,
        tuning=EkfTuning(**config.tuning.ekf),
    )


@dataclass(frozen=True)
class RegisteredEkf:
    """An EKF of the registry (:data:`smoother.pipeline.registry.ESTIMATORS`): the filter
    ``kind``, with its RTS smoother when ``smooth``; an
    :class:`~smoother.estimate.Estimator`."""

    kind: FilterKind
    smooth: bool

    def __call__(
        self,
        data: SensorData,
        config: Config,
        options: EstimatorOptions,
        *,
        progress: Progress | None = None,
    ) -> Estimate:
        """Run the filter (and smoother) with the settings ``options`` ask for."""
        settings = settings_from_options(self.kind, self.smooth, options, config)
        return run_ekf(data, config, settings, progress=progress)


#: The kinematic EKF (paper section IV.C), with the DVL by default.
ekf_kinematic = RegisteredEkf(FilterKind.KINEMATIC, smooth=False)
#: The hydrodynamic EKF (paper section IV), without the DVL by default.
ekf_hydro = RegisteredEkf(FilterKind.HYDRODYNAMIC, smooth=False)
#: The kinematic EKF followed by its RTS smoother.
rts_kinematic = RegisteredEkf(FilterKind.KINEMATIC, smooth=True)
#: The hydrodynamic EKF followed by its RTS smoother.
rts_hydro = RegisteredEkf(FilterKind.HYDRODYNAMIC, smooth=True)
