"""``run_isam2``: the whole smoother, from SensorData and Config to a SmootherResult.

Stages (each timed in ``summary["stage_seconds"]``):

1. ``plan``: which sensors are used (:mod:`smoother.graph.plan`), keyframes
   (:mod:`smoother.graph.keyframes`), initial state, measurement preparation;
2. ``forward``: the causal fixed-lag iSAM2 pass (:mod:`smoother.graph.incremental`);
3. ``batch``: Gauss-Newton over the full graph (:mod:`smoother.graph.batch`);
4. ``marginals``: covariances from the full graph (:mod:`smoother.graph.marginals`).

A gtsam solver failure (an unobservable direction) becomes an
:class:`~smoother.errors.EstimationError` naming the quantity and keyframe.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any

import gtsam
import numpy as np
from numpy.typing import NDArray

from factors.axis_parameters import Axis
from factors.keys import DVL_BORESIGHT_KEY, DVL_SCALE_KEY, KeyframeKeys
from smoother.calibration import BORESIGHT_BODY_AXES, BORESIGHT_FRAME, boresight_cov_body
from smoother.config.model import Config
from smoother.estimate import Estimate, InnovationLog
from smoother.graph.batch import BatchResult, gauss_newton, keyframe_ordering
from smoother.graph.builder import FactorKind, GraphBuilder
from smoother.graph.diagnose import solver_error
from smoother.graph.incremental import CausalTrajectory, ForwardPass, run_forward
from smoother.graph.initial import InitialState, initial_state
from smoother.graph.keyframes import KeyframeSchedule, select_keyframes
from smoother.graph.marginals import KeyframeMarginals, keyframe_marginals
from smoother.graph.options import SmootherOptions
from smoother.graph.plan import SensorPlan, plan_sensors
from smoother.graph.residuals import residual_log
from smoother.progress import Progress
from smoother.quaternions import to_rotation_matrices
from smoother.rotations import R_to_quat_wxyz
from smoother.streams import SensorData

FloatArray = NDArray[np.float64]

ESTIMATOR_NAME = "isam2"
_S_PER_NS = 1e-9


@dataclass(frozen=True)
class SmootherResult:
    """What the smoother produced.

    ``smoothed``: the full-graph solution at the keyframes with marginal
    covariances, the water current and the DVL/heading residual logs
    (``innovations``); ``causal``: the fixed-lag estimate of each keyframe
    right after it was added, with iSAM2's marginal covariances; ``calibration``: the
    mission-wide parameters with sigmas (JSON-ready); ``summary``: facts about
    the run (JSON-ready).
    """

    smoothed: Estimate
    causal: Estimate
    calibration: dict[str, Any]
    summary: dict[str, Any]


@dataclass(frozen=True)
class Preparation:
    """What the passes start from: the sensor plan, keyframes, initial state, builder."""

    plan: SensorPlan
    schedule: KeyframeSchedule
    initial: InitialState
    builder: GraphBuilder


def prepare(data: SensorData, config: Config, options: SmootherOptions) -> Preparation:
    """Stage 1 of :func:`run_isam2` (see the module docstring)."""
    plan = plan_sensors(data, config, options)
    schedule = select_keyframes(
        plan.t_start_ns,
        plan.t_end_ns,
        plan.dvl.t_ns if plan.dvl is not None else np.zeros(0, dtype=np.int64),
        plan.dvl_rows,
        max_interval_s=options.keyframe_max_interval_s,
        min_interval_s=options.keyframe_min_interval_s,
    )
    initial = initial_state(
        plan.t_start_ns,
        data.imu,
        mag=plan.mag,
        dvl=plan.dvl,
        dvl_rows=plan.dvl_rows,
        depth=plan.depth,
        config=config,
        options=options,
    )
    builder = GraphBuilder(data, config, options, plan, schedule)
    ahrs_yaw = builder.ahrs.first_yaw()
    if not initial.heading_from_mag and ahrs_yaw is not None:
        initial = initial.with_yaw(ahrs_yaw)
    return Preparation(plan=plan, schedule=schedule, initial=initial, builder=builder)


@dataclass(frozen=True)
class SmootherState:
    """A finished smoothing, kept to smooth again with more factors
    (:func:`smoother.graph.closures.resmooth`): the inputs, the preparation, the causal pass
    (its graph holds every factor but the extra ones), the full pass and its marginals,
    the extra factors of the full pass and the time per stage (s)."""

    data: SensorData
    options: SmootherOptions
    prepared: Preparation
    forward: ForwardPass
    batch: BatchResult
    marginals: KeyframeMarginals | None
    extra: gtsam.NonlinearFactorGraph
    stage_seconds: dict[str, float]


def smooth(
    data: SensorData,
    config: Config,
    options: SmootherOptions | None = None,
    *,
    progress: Progress | None = None,
) -> SmootherState:
    """Stages 1-4 of the module docstring; :func:`smoother_result` makes the result."""
    options = options if options is not None else SmootherOptions()
    stage_seconds: dict[str, float] = {}
    if progress is not None:
        progress.stage("plan", total=None)
    clock = time.perf_counter()
    prepared = prepare(data, config, options)
    schedule = prepared.schedule
    stage_seconds["plan"] = time.perf_counter() - clock

    try:
        if progress is not None:
            progress.stage("forward", total=len(schedule))
        clock = time.perf_counter()
        forward = run_forward(prepared.builder, prepared.initial, progress)
        stage_seconds["forward"] = time.perf_counter() - clock
    except RuntimeError as err:
        raise solver_error(err, schedule.t_ns, data.source) from err
    extra = gtsam.NonlinearFactorGraph()
    batch, marginals, stage_seconds = _full_pass(
        data,
        options,
        prepared,
        forward,
        extra,
        start=forward.values,
        marginals=True,
        progress=progress,
        stage_seconds=stage_seconds,
    )
    return SmootherState(data, options, prepared, forward, batch, marginals, extra, stage_seconds)


def full_pass(
    state: SmootherState,
    extra: gtsam.NonlinearFactorGraph,
    *,
    start: gtsam.Values,
    without: frozenset[int] = frozenset(),
    colamd: bool = False,
    marginals: bool = True,
    progress: Progress | None = None,
) -> SmootherState:
    """Stages 3 and 4 again on the causal pass's graph, less its factors at the indices
    ``without``, plus ``extra`` (instead of the state's extra factors) from ``start``, in
    the keyframes' time order or by COLAMD (``colamd``); marginals when the options and
    ``marginals`` ask for them."""
    batch, covariances, stage_seconds = _full_pass(
        state.data,
        state.options,
        state.prepared,
        state.forward,
        extra,
        start=start,
        without=without,
        colamd=colamd,
        marginals=marginals,
        progress=progress,
        stage_seconds=state.stage_seconds,
    )
    return replace(
        state, batch=batch, marginals=covariances, extra=extra, stage_seconds=stage_seconds
    )


def _full_pass(
    data: SensorData,
    options: SmootherOptions,
    prepared: Preparation,
    forward: ForwardPass,
    extra: gtsam.NonlinearFactorGraph,
    *,
    start: gtsam.Values,
    without: frozenset[int] = frozenset(),
    colamd: bool = False,
    marginals: bool,
    progress: Progress | None,
    stage_seconds: dict[str, float],
) -> tuple[BatchResult, KeyframeMarginals | None, dict[str, float]]:
    """Gauss-Newton over the causal pass's graph (less ``without``) and ``extra``, then
    the marginals."""
    schedule = prepared.schedule
    graph = gtsam.NonlinearFactorGraph()
    if without:
        for i in range(forward.graph.size()):
            if i not in without:
                graph.add(forward.graph.at(i))
    else:
        graph.push_back(forward.graph)
    graph.push_back(extra)
    global_keys = prepared.builder.global_keys()
    seconds = dict(stage_seconds)
    try:
        if progress is not None:
            progress.stage("batch", total=None)
        batch = gauss_newton(
            graph,
            start,
            (
                gtsam.Ordering.ColamdNonlinearFactorGraph(graph)
                if colamd
                else keyframe_ordering(len(schedule), global_keys)
            ),
            max_iterations=options.batch_max_iterations,
            relative_tolerance=options.batch_relative_tolerance,
        )
        seconds["batch"] = batch.seconds
        covariances = None
        if options.compute_marginals and marginals:
            if progress is not None:
                progress.stage("marginals", total=None)
            covariances = keyframe_marginals(batch.linear, batch.values, len(schedule), global_keys)
            seconds["marginals"] = covariances.seconds
    except RuntimeError as err:
        raise solver_error(err, schedule.t_ns, data.source) from err
    return batch, covariances, seconds


def smoother_result(state: SmootherState) -> SmootherResult:
    """The estimates, calibration and summary of a smoothing (module docstring)."""
    plan, schedule, builder = state.prepared.plan, state.prepared.schedule, state.prepared.builder
    forward, batch, marginals = state.forward, state.batch, state.marginals
    residuals = _residuals(forward, batch.values, schedule, state.options)
    smoothed = _smoothed_estimate(batch.values, schedule, marginals, residuals)
    causal = _causal_estimate(forward.causal, schedule)
    calibration = _calibration(builder, batch.values, marginals)
    summary = _summary(
        state.data,
        plan=plan,
        schedule=schedule,
        options=state.options,
        forward=forward,
        batch=batch,
        smoothed=smoothed,
        stage_seconds=state.stage_seconds,
        calibration=calibration,
    )
    return SmootherResult(
        smoothed=smoothed, causal=causal, calibration=calibration, summary=summary
    )


def run_isam2(
    data: SensorData,
    config: Config,
    options: SmootherOptions | None = None,
    *,
    progress: Progress | None = None,
) -> SmootherResult:
    """Smooth one mission (see the module docstring)."""
    return smoother_result(smooth(data, config, options, progress=progress))


def _nan_covariances(count: int) -> FloatArray:
    return np.full((count, 3, 3), np.nan)


def _smoothed_estimate(
    values: gtsam.Values,
    schedule: KeyframeSchedule,
    marginals: KeyframeMarginals | None,
    residuals: dict[str, InnovationLog],
) -> Estimate:
    count = len(schedule)
    p_n = np.empty((count, 3))
    q_nb = np.empty((count, 4))
    v_n = np.empty((count, 3))
    v_b = np.empty((count, 3))
    c_n = np.empty((count, 3))
    for k in range(count):
        keys = KeyframeKeys.at(k)
        pose = values.atPose3(keys.pose)
        R_nb = pose.rotation().matrix()
        p_n[k] = pose.translation()
        q_nb[k] = R_to_quat_wxyz(R_nb)
        v_n[k] = values.atPoint3(keys.velocity)
        v_b[k] = R_nb.T @ v_n[k]
        c_n[k] = values.atPoint3(keys.current)
    if marginals is None:
        covariances = [_nan_covariances(count) for _ in range(4)]
    else:
        covariances = [
            marginals.cov_p_n,
            marginals.cov_v_n,
            marginals.cov_theta_b,
            marginals.cov_c_n,
        ]
    return Estimate(
        estimator=ESTIMATOR_NAME,
        t_ns=schedule.t_ns,
        p_n=p_n,
        q_nb_wxyz=q_nb,
        v_n=v_n,
        v_b=v_b,
        cov_p_n=covariances[0],
        cov_v_n=covariances[1],
        cov_theta_b=covariances[2],
        c_n=c_n,
        cov_c_n=covariances[3],
        innovations=residuals,
    )


def _causal_estimate(causal: CausalTrajectory, schedule: KeyframeSchedule) -> Estimate:
    R_nb = to_rotation_matrices(causal.q_nb_wxyz)
    v_b = np.einsum("nji,nj->ni", R_nb, causal.v_n)
    return Estimate(
        estimator=f"{ESTIMATOR_NAME}-causal",
        t_ns=schedule.t_ns,
        p_n=causal.p_n,
        q_nb_wxyz=causal.q_nb_wxyz,
        v_n=causal.v_n,
        v_b=v_b,
        cov_p_n=causal.cov_p_n,
        cov_v_n=causal.cov_v_n,
        cov_theta_b=causal.cov_theta_b,
        c_n=causal.c_n,
        cov_c_n=causal.cov_c_n,
    )


def _residuals(
    forward: ForwardPass,
    values: gtsam.Values,
    schedule: KeyframeSchedule,
    options: SmootherOptions,
) -> dict[str, InnovationLog]:
    out = {}
    for sensor, kind in (
        ("dvl", FactorKind.DVL),
        ("mag", FactorKind.MAG),
        ("ahrs", FactorKind.AHRS),
    ):
        if kind in forward.index:
            out[sensor] = residual_log(
                sensor,
                forward.graph,
                values=values,
                index=forward.index[kind],
                keyframes_ns=schedule.t_ns,
                outlier_threshold=options.outlier_threshold,
            )
    return out


def _sigma(cov: FloatArray | None, row: int) -> float:
    if cov is None:
        return float("nan")
    return float(np.sqrt(max(cov[row, row], 0.0)))


def _calibration(
    builder: GraphBuilder, values: gtsam.Values, marginals: KeyframeMarginals | None
) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for axis, key in builder.model_scales_keys().items():
        scales = values.atVector(key)
        cov = None if marginals is None else marginals.globals[key]
        out[f"{Axis(axis).name.lower()}_model"] = {
            "drag_scale": float(scales[0]),
            "drag_scale_sigma": _sigma(cov, 0),
            "thrust_scale": float(scales[1]),
            "thrust_scale_sigma": _sigma(cov, 1),
            "correlation": (
                float(cov[0, 1] / np.sqrt(cov[0, 0] * cov[1, 1])) if cov is not None else None
            ),
        }
    if builder.dvl_scale_key is not None:
        cov = None if marginals is None else marginals.globals[DVL_SCALE_KEY]
        out["dvl_scale_factor"] = {
            "value": float(values.atVector(DVL_SCALE_KEY)[0]),
            "sigma": _sigma(cov, 0),
        }
    if builder.dvl_boresight_key is not None:
        cov = None if marginals is None else marginals.globals[DVL_BORESIGHT_KEY]
        boresight = values.atRot3(DVL_BORESIGHT_KEY)
        dvl = builder.config.sensors.dvl
        assert dvl is not None  # a boresight key exists only with a DVL
        R_b_dvl = np.asarray(dvl.mounting.R_b_s) @ boresight.matrix()
        cov_b = None if cov is None else boresight_cov_body(R_b_dvl, np.asarray(cov))
        out["dvl_boresight"] = {
            "rpy_deg": np.degrees(boresight.rpy()).tolist(),
            "sigma_deg": [math.degrees(_sigma(cov, i)) for i in range(3)],
            "sigma_body_deg": [math.degrees(_sigma(cov_b, i)) for i in range(3)],
            "covariance_rad2": None if cov is None else np.asarray(cov).tolist(),
            "prior_sigma_deg": math.degrees(builder.options.dvl_boresight_prior_sigma),
            "prior": builder.options.boresight_prior().to_json(),
            "frame": BORESIGHT_FRAME,
            "sigma_body_frame": BORESIGHT_BODY_AXES,
        }
    for key in builder.ahrs.global_keys():
        cov = None if marginals is None else marginals.globals[key]
        out["ahrs_heading_bias"] = {
            "value_deg": math.degrees(float(values.atVector(key)[0])),
            "sigma_deg": math.degrees(_sigma(cov, 0)),
            "meaning": "the AHRS heading minus the true heading",
        }
    last = KeyframeKeys.at(len(builder.schedule) - 1)
    bias = values.atConstantBias(last.bias)
    out["imu_bias_final"] = {
        "accelerometer_m_s2": bias.accelerometer().tolist(),
        "gyroscope_rad_s": bias.gyroscope().tolist(),
        "frame": "IMU",
    }
    return out


def _summary(
    data: SensorData,
    *,
    plan: SensorPlan,
    schedule: KeyframeSchedule,
    options: SmootherOptions,
    forward: ForwardPass,
    batch: BatchResult,
    smoothed: Estimate,
    stage_seconds: dict[str, float],
    calibration: dict[str, Any],
) -> dict[str, Any]:
    intervals_s = np.diff(schedule.t_ns).astype(np.float64) * _S_PER_NS
    duration = float(intervals_s.sum())
    with_dvl = schedule.has_dvl[1:]
    tenth = max(1, len(schedule) // 10)
    update_ms = forward.update_s * 1e3
    return {
        "estimator": ESTIMATOR_NAME,
        "source": data.source,
        "duration_s": duration,
        "distance_travelled_m": smoothed.distance_travelled_m(),
        "keyframes": len(schedule),
        "keyframes_with_dvl": int(schedule.has_dvl.sum()),
        "dvl_reports": 0 if data.dvl is None else len(data.dvl),
        "dvl_reports_usable": int(plan.dvl_rows.size),
        "dvl_reports_skipped": schedule.skipped_dvl,
        "dvl_availability": float(intervals_s[with_dvl].sum() / duration) if duration else 0.0,
        "sensors": {
            "dvl": plan.uses_dvl,
            "magnetometer": plan.mag is not None,
            "ahrs": plan.ahrs is not None,
            "depth": plan.depth is not None,
            "hydrodynamic_model": plan.thrusters is not None,
            "model_calibration": plan.calibrate_model,
            "dvl_scale": plan.calibrate_dvl_scale,
        },
        "heading_source": plan.heading_source,
        "notes": list(plan.notes),
        "stage_seconds": stage_seconds,
        "update_ms": {
            "mean": float(update_ms.mean()),
            "first_10_percent": float(update_ms[1 : 1 + tenth].mean()),
            "last_10_percent": float(update_ms[-tenth:].mean()),
        },
        "batch": {
            "iterations": batch.iterations,
            "errors": batch.errors,
            "converged": batch.converged,
        },
        "final_horizontal_sigma_m": smoothed.final_horizontal_sigma_m(),
        "calibration": calibration,
        "options": {
            "lag_s": options.lag_s,
            "keyframe_max_interval_s": options.keyframe_max_interval_s,
            "dvl_outages_s": [list(o) for o in options.dvl_outages_s],
            "use_dvl": options.use_dvl,
            "use_hydro": options.use_hydro,
            "use_mag": options.use_mag,
        },
    }
