"""Factors of the navigation graph, keyframe by keyframe, from SensorData and Config.

Variables (:mod:`factors.keys`): per keyframe ``k`` the pose ``X(k)``, NED
velocity ``V(k)``, IMU bias ``B(k)`` and water current ``C(k)``; mission-wide
the DVL scale ``S(0)`` and the model scales ``M(0)`` (surge), ``M(1)`` (sway),
each ``[drag_scale, thrust_scale]``, when calibrated.

Per keyframe interval ``(k-1, k)``:

- ``CombinedImuFactor`` over the IMU samples held in ``[t_{k-1}, t_k)`` (the
  straddling sample split at both ends, :func:`factors.imu.preintegrate`),
  preintegrated at the latest bias estimate;
- the current random walk (:func:`factors.current.current_random_walk_factor`).

Per model span (consecutive keyframes covering at least ``model_interval_s``,
see :func:`model_spans`): the through-water speed prediction along surge (and
sway) from the thruster inputs held over the span
(:func:`factors.hydrodynamic_speed.hydrodynamic_speed_factor`), sigma ``q sqrt(dt)``, with
the Coriolis coupling of the measured body rates and the forces of the fins
(:mod:`smoother.graph.fin_model`) of a fin-steered vehicle; none before the first
thruster input. Spans longer than one keyframe interval cost fewer Python
callbacks where the DVL makes keyframes dense; the model's information (the
mean acceleration against the thrust and drag) is nearly the same.

Per keyframe ``k``: the DVL report fused there (robust kernel, per-report sigma
from its covariance, at least the floor, optional scale variable), the
magnetometer field averaged near ``t_k`` (its 3-D direction, built-in
``AttitudeFactorPose3``, or the tilt-compensated yaw, :class:`MagFactor`), the
AHRS's heading or attitude (:mod:`smoother.graph.ahrs`) and the interpolated depth
(:mod:`smoother.graph.measurements`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import gtsam
import numpy as np
from numpy.typing import NDArray

from factors.axis_integration import ThrustSegments
from factors.axis_parameters import Axis
from factors.current import current_prior_factor, current_random_walk_factor
from factors.depth import depth_factor
from factors.dvl import dvl_factor
from factors.heading import (
    direction_sigma,
    field_declination,
    field_direction_factor,
    heading_factor,
    heading_sigma,
)
from factors.hydrodynamic_speed import CoriolisCoupling, hydrodynamic_speed_factor
from factors.imu import combined_imu_factor, make_preintegration_params, preintegrate
from factors.keys import DVL_BORESIGHT_KEY, DVL_SCALE_KEY, KeyframeKeys, model_scales_key
from smoother.config.model import Config
from smoother.graph.ahrs import AhrsTerms
from smoother.graph.axis_model import axis_parameters
from smoother.graph.fin_model import FinTerms
from smoother.graph.initial import InitialState, calibrated_field
from smoother.graph.keyframes import KeyframeSchedule
from smoother.graph.measurements import (
    HeldSignal,
    gyro_at,
    keyframe_depths,
    keyframe_headings,
    prepare_imu,
)
from smoother.graph.options import MagFactor, SmootherOptions
from smoother.graph.plan import SensorPlan
from smoother.heading_source import ahrs_spec_of
from smoother.streams import SensorData
from smoother.vehicle import HydrodynamicModel

FloatArray = NDArray[np.float64]

_S_PER_NS = 1e-9
#: Depth samples further than this from a keyframe on either side are not interpolated (s).
_DEPTH_MAX_GAP_S = 0.5


class FactorKind(Enum):
    """What a factor measures (for residual reports and bookkeeping)."""

    PRIOR = "prior"
    IMU = "imu"
    DVL = "dvl"
    MAG = "mag"
    DEPTH = "depth"
    AHRS = "ahrs"
    SURGE = "surge"
    SWAY = "sway"
    CURRENT = "current"


@dataclass(frozen=True)
class TaggedFactor:
    """A factor with what it measures and the keyframe it belongs to."""

    kind: FactorKind
    keyframe: int
    factor: gtsam.NonlinearFactor


def model_spans(
    keyframes_ns: NDArray[np.int64], first_input_ns: int, interval_s: float
) -> dict[int, int]:
    """Keyframe spans of the model factors: ``{end keyframe: start keyframe}``.

    Spans are consecutive, start at the first keyframe at which a thruster
    input holds, and each ends at the first keyframe at least ``interval_s``
    after its start (the last one may be shorter, never empty).
    """
    spans: dict[int, int] = {}
    start = int(np.searchsorted(keyframes_ns, first_input_ns))
    interval_ns = round(interval_s * 1e9)
    count = len(keyframes_ns)
    while start < count - 1:
        end = int(np.searchsorted(keyframes_ns, keyframes_ns[start] + interval_ns))
        end = min(max(end, start + 1), count - 1)
        spans[end] = start
        start = end
    return spans


def _boresight_prior(options: SmootherOptions) -> tuple[gtsam.Rot3, gtsam.noiseModel.Base]:
    """The DVL boresight's prior mean and noise (:meth:`SmootherOptions.boresight_prior`),
    on the right tangent as :class:`gtsam.PriorFactorRot3` measures it:
    ``Log(B_prior^-1 B)``."""
    prior = options.boresight_prior()
    assert prior.cov_rad2 is not None  # boresight_prior() always gives one
    noise = gtsam.noiseModel.Gaussian.Covariance(np.array(prior.cov_rad2, dtype=float))
    return gtsam.Rot3(prior.rotation()), noise


class GraphBuilder:
    """Builds the factors of each keyframe; measurements are prepared once, vectorised."""

    def __init__(
        self,
        data: SensorData,
        config: Config,
        options: SmootherOptions,
        plan: SensorPlan,
        schedule: KeyframeSchedule,
    ) -> None:
        self.config = config
        self.options = options
        self.plan = plan
        self.schedule = schedule
        imu_spec = config.sensors.imu
        self.R_b_imu = np.asarray(imu_spec.mounting.R_b_s, dtype=float)
        self.imu_params = make_preintegration_params(
            gyro_noise_density=imu_spec.gyro_noise_density,
            accel_noise_density=imu_spec.accel_noise_density,
            gyro_bias_random_walk=imu_spec.gyro_bias_random_walk,
            accel_bias_random_walk=imu_spec.accel_bias_random_walk,
            R_b_imu=self.R_b_imu,
            t_b_imu=np.asarray(imu_spec.mounting.t_b_s, dtype=float),
            gravity=config.vehicle.gravity,
        )
        self.imu = prepare_imu(data.imu, imu_spec.mounting, options.angular_acceleration_window_s)
        self.gyro = HeldSignal(self.imu.hold_t_ns, self.imu.omega_imu)
        t_k = schedule.t_ns

        self.dvl_scale_key = DVL_SCALE_KEY if plan.calibrate_dvl_scale else None
        self.dvl_boresight_key = DVL_BORESIGHT_KEY if plan.calibrate_dvl_boresight else None
        self._prepare_dvl()
        self._prepare_heading(t_k)
        self.ahrs = AhrsTerms(
            plan.ahrs,
            ahrs_spec_of(config) if plan.ahrs is not None else None,
            t_k,
            R_b_imu=self.R_b_imu,
            gyro=self.gyro,
            window_s=options.ahrs_window_s,
            sigma_floor=options.ahrs_sigma_floor,
        )
        self._prepare_depth(t_k)
        self._prepare_model()

    # -- preparation ---------------------------------------------------------------------------

    def _prepare_dvl(self) -> None:
        dvl, spec = self.plan.dvl, self.config.sensors.dvl
        rows = self.schedule.dvl_row
        self.dvl_velocity = np.full((len(rows), 3), np.nan)
        self.dvl_sigma = np.full(len(rows), np.nan)
        self.dvl_gyro = np.full((len(rows), 3), np.nan)
        if dvl is None or spec is None:
            return
        used = rows >= 0
        r = rows[used]
        self.dvl_velocity[used] = dvl.v_dvl[r]
        variances = np.diagonal(dvl.cov_dvl[r], axis1=1, axis2=2)
        reported = np.sqrt(np.fmax.reduce(variances, axis=1))  # NaN only if all are NaN
        sigma = np.where(np.isfinite(reported) & (reported > 0.0), reported, spec.noise_sigma)
        self.dvl_sigma[used] = np.maximum(sigma, self.options.dvl_sigma_floor)
        self.dvl_gyro[used] = gyro_at(self.imu, dvl.t_ns[r])

    def _prepare_heading(self, t_k: NDArray[np.int64]) -> None:
        mag, spec = self.plan.mag, self.config.sensors.mag
        self.mag_field_b = np.full((len(t_k), 3), np.nan)
        self.mag_sigma = np.full(len(t_k), np.nan)
        self.declination = 0.0
        self.field_n = np.array([1.0, 0.0, 0.0])
        if mag is None or spec is None:
            return
        self.declination = field_declination(spec.field_n)
        self.field_n = np.asarray(spec.field_n, dtype=float)
        headings = keyframe_headings(
            t_k,
            mag,
            field_mag=calibrated_field(mag.m_mag, self.config),
            R_b_mag=np.asarray(spec.mounting.R_b_s, dtype=float),
            R_b_imu=self.R_b_imu,
            gyro=self.gyro,
            window_s=self.options.mag_window_s,
        )
        per_sample = (
            heading_sigma(spec.noise_sigma, spec.field_n)
            if self.options.mag_factor is MagFactor.YAW
            else direction_sigma(spec.noise_sigma, spec.field_n)
        )
        with np.errstate(divide="ignore"):
            averaged = per_sample / np.sqrt(headings.count.astype(np.float64))
        self.mag_field_b = headings.field_b
        self.mag_sigma = np.where(
            headings.count > 0, np.maximum(averaged, self.options.heading_sigma_floor), np.nan
        )

    def _prepare_depth(self, t_k: NDArray[np.int64]) -> None:
        depth, spec = self.plan.depth, self.config.sensors.depth
        self.depth_at_keyframe = np.full(len(t_k), np.nan)
        self.depth_sigma = self.options.depth_sigma_floor
        if depth is None or spec is None:
            return
        self.depth_at_keyframe = keyframe_depths(t_k, depth, _DEPTH_MAX_GAP_S)
        sigma = spec.depth_sigma(self.config.vehicle.gravity)
        self.depth_sigma = max(sigma, self.options.depth_sigma_floor)

    def _prepare_model(self) -> None:
        thrusters = self.plan.thrusters
        self.axes: tuple[Axis, ...] = ()
        self.model_span_start: dict[int, int] = {}
        self._span_ends = np.zeros(0, dtype=np.int64)
        if thrusters is None:
            return
        model = HydrodynamicModel(self.config.vehicle)
        self.fin_terms = FinTerms(self.config.vehicle, self.plan.fins)
        tau = model.thrusters.tau(model.thrusters.static_forces(thrusters.u))
        self.axes = (Axis.SURGE, Axis.SWAY) if self.options.hydro_sway else (Axis.SURGE,)
        self.thrust = HeldSignal(thrusters.t_ns, tau[:, [int(axis) for axis in self.axes]])
        self.axis_params = {axis: axis_parameters(model, axis) for axis in self.axes}
        self.axis_noise = {
            Axis.SURGE: self.options.surge_process_noise,
            Axis.SWAY: self.options.sway_process_noise,
        }
        self.masses_b = np.diag(model.M)[:3].copy()
        self.axis_models = {
            Axis.SURGE: self.options.surge_model,
            Axis.SWAY: self.options.sway_model,
        }
        self.model_span_start = model_spans(
            self.schedule.t_ns, int(thrusters.t_ns[0]), self.options.model_interval_s
        )
        self._span_ends = np.array(sorted(self.model_span_start), dtype=np.int64)

    # -- keys and globals ----------------------------------------------------------------------

    def splits_no_span(self, k: int) -> bool:
        """Whether no model span has keyframe ``k`` strictly inside it (a window may end there)."""
        position = int(np.searchsorted(self._span_ends, k))
        if position >= len(self._span_ends):
            return True
        end = int(self._span_ends[position])
        return not self.model_span_start[end] < k < end

    def model_scales_keys(self) -> dict[Axis, int]:
        """Keys of the calibrated model scales (empty when calibration is off)."""
        if not self.plan.calibrate_model:
            return {}
        return {axis: model_scales_key(int(axis)) for axis in self.axes}

    def global_keys(self) -> list[int]:
        """Mission-wide variables (kept in the fixed-lag window)."""
        keys = list(self.model_scales_keys().values())
        if self.dvl_scale_key is not None:
            keys.append(self.dvl_scale_key)
        if self.dvl_boresight_key is not None:
            keys.append(self.dvl_boresight_key)
        keys.extend(self.ahrs.global_keys())
        return keys

    # -- factors ----------------------------------------------------------------------------

    def prior_factors(self, initial: InitialState) -> tuple[list[TaggedFactor], gtsam.Values]:
        """Priors at keyframe 0 and on the globals, and their initial values (module initial)."""
        options, spec = self.options, self.config.sensors.imu
        keys = KeyframeKeys.at(0)
        yaw_sigma = (
            options.initial_yaw_sigma
            if initial.heading_from_mag or initial.heading_from_ahrs
            else options.initial_roll_pitch_sigma
        )
        pose = gtsam.Pose3(gtsam.Rot3(initial.R_nb), initial.p_n)
        pose_sigmas = np.array(
            [options.initial_roll_pitch_sigma, options.initial_roll_pitch_sigma, yaw_sigma]
            + [options.initial_position_sigma] * 3
        )
        bias_sigmas = np.array([spec.accel_bias_sigma] * 3 + [spec.gyro_bias_sigma] * 3)
        factors = [
            gtsam.PriorFactorPose3(keys.pose, pose, gtsam.noiseModel.Diagonal.Sigmas(pose_sigmas)),
            gtsam.PriorFactorPoint3(
                keys.velocity,
                initial.v_n,
                gtsam.noiseModel.Isotropic.Sigma(3, initial.velocity_sigma),
            ),
            gtsam.PriorFactorConstantBias(
                keys.bias,
                gtsam.imuBias.ConstantBias(),
                gtsam.noiseModel.Diagonal.Sigmas(bias_sigmas),
            ),
            current_prior_factor(
                keys.current,
                sigma_horizontal=self.plan.current_prior_sigma,
                sigma_vertical=options.current_vertical_sigma,
            ),
        ]
        values = gtsam.Values()
        values.insert(keys.pose, pose)
        values.insert(keys.velocity, initial.v_n)
        values.insert(keys.bias, gtsam.imuBias.ConstantBias())
        values.insert(keys.current, np.zeros(3))
        for axis, key in self.model_scales_keys().items():
            identified = np.asarray(self.axis_models[axis].scales, dtype=float)
            sigmas = self.axis_models[axis].sigmas
            scale_noise = gtsam.noiseModel.Diagonal.Sigmas(
                np.full(2, options.model_scale_prior_sigma) if sigmas is None else np.array(sigmas)
            )
            factors.append(gtsam.PriorFactorVector(key, identified, scale_noise))
            values.insert(key, identified)
        if self.dvl_scale_key is not None:
            noise = gtsam.noiseModel.Isotropic.Sigma(1, options.dvl_scale_prior_sigma)
            factors.append(gtsam.PriorFactorVector(self.dvl_scale_key, np.zeros(1), noise))
            values.insert(self.dvl_scale_key, np.zeros(1))
        if self.dvl_boresight_key is not None:
            mean, boresight_noise = _boresight_prior(options)
            factors.append(gtsam.PriorFactorRot3(self.dvl_boresight_key, mean, boresight_noise))
            values.insert(self.dvl_boresight_key, mean)
        bias_priors, bias_values = self.ahrs.prior()
        factors.extend(bias_priors)
        values.insert(bias_values)
        return [TaggedFactor(FactorKind.PRIOR, 0, f) for f in factors], values

    def keyframe_factors(self, k: int) -> list[TaggedFactor]:
        """DVL, magnetometer and depth factors at keyframe ``k`` (those it has)."""
        keys = KeyframeKeys.at(k)
        out: list[TaggedFactor] = []
        dvl_spec = self.config.sensors.dvl
        if self.schedule.dvl_row[k] >= 0 and dvl_spec is not None:
            factor = dvl_factor(
                keys,
                self.dvl_velocity[k],
                self.dvl_gyro[k],
                R_b_dvl=np.asarray(dvl_spec.mounting.R_b_s, dtype=float),
                t_b_dvl=np.asarray(dvl_spec.mounting.t_b_s, dtype=float),
                R_b_imu=self.R_b_imu,
                sigma=float(self.dvl_sigma[k]),
                robust=self.options.dvl_robust,
                scale_key=self.dvl_scale_key,
                boresight_key=self.dvl_boresight_key,
            )
            out.append(TaggedFactor(FactorKind.DVL, k, factor))
        if math.isfinite(self.mag_sigma[k]):
            out.append(TaggedFactor(FactorKind.MAG, k, self._mag_factor(k, keys.pose)))
        out.extend(TaggedFactor(FactorKind.AHRS, k, f) for f in self.ahrs.factors(k, keys.pose))
        depth_spec = self.config.sensors.depth
        if math.isfinite(self.depth_at_keyframe[k]) and depth_spec is not None:
            depth = depth_factor(
                keys.pose,
                float(self.depth_at_keyframe[k]),
                t_b_depth=np.asarray(depth_spec.mounting.t_b_s, dtype=float),
                sigma=self.depth_sigma,
            )
            out.append(TaggedFactor(FactorKind.DEPTH, k, depth))
        return out

    def _mag_factor(self, k: int, pose_key: int) -> gtsam.NonlinearFactor:
        """The magnetometer factor of keyframe ``k`` (field in the body frame, see measurements)."""
        sigma = float(self.mag_sigma[k])
        if self.options.mag_factor is MagFactor.YAW:
            return heading_factor(
                pose_key,
                self.mag_field_b[k],
                R_b_mag=np.eye(3),
                declination=self.declination,
                sigma=sigma,
                robust=self.options.heading_robust,
            )
        return field_direction_factor(
            pose_key,
            self.mag_field_b[k],
            R_b_mag=np.eye(3),
            field_n=self.field_n,
            sigma=sigma,
            robust=self.options.heading_robust,
        )

    def interval_factors(
        self, k: int, bias: gtsam.imuBias.ConstantBias
    ) -> tuple[gtsam.PreintegratedCombinedMeasurements, list[TaggedFactor]]:
        """IMU and current factors between keyframes ``k - 1`` and ``k``, and the model
        factors of the span ending at ``k`` (if one does).

        ``bias`` is the bias estimate the IMU is preintegrated at (and the body
        rates of the model's Coriolis coupling are corrected with).
        """
        t_i, t_j = int(self.schedule.t_ns[k - 1]), int(self.schedule.t_ns[k])
        keys_i, keys_j = KeyframeKeys.at(k - 1), KeyframeKeys.at(k)
        imu = self.imu
        pim = preintegrate(
            self.imu_params,
            imu.hold_t_ns,
            imu.f_imu,
            imu.omega_imu,
            t_start_ns=t_i,
            t_end_ns=t_j,
            bias=bias,
            sample_t_ns=imu.t_ns,
        )
        dt_s = (t_j - t_i) * _S_PER_NS
        out = [
            TaggedFactor(FactorKind.IMU, k, combined_imu_factor(pim, keys_i, keys_j)),
            TaggedFactor(
                FactorKind.CURRENT,
                k,
                current_random_walk_factor(
                    keys_i.current,
                    keys_j.current,
                    dt_s,
                    q_horizontal=self.plan.current_random_walk,
                    q_vertical=self.options.current_vertical_sigma,
                ),
            ),
        ]
        start = self.model_span_start.get(k)
        if start is not None:
            out.extend(self._model_factors(start, k, bias))
        return pim, out

    def _model_factors(
        self, i: int, j: int, bias: gtsam.imuBias.ConstantBias
    ) -> list[TaggedFactor]:
        """Surge (and sway) speed prediction from keyframe ``i`` to ``j``.

        The span is cut into the fewest equal sub-steps of at most
        ``model_step_s``; thrust and body rates are their means over each.
        """
        t_i, t_j = int(self.schedule.t_ns[i]), int(self.schedule.t_ns[j])
        steps = max(1, math.ceil((t_j - t_i) * _S_PER_NS / self.options.model_step_s - 1e-9))
        edges = t_i + (np.arange(steps + 1, dtype=np.int64) * (t_j - t_i)) // steps
        durations_s = np.diff(edges).astype(np.float64) * _S_PER_NS
        forces = self.thrust.mean(edges)
        omega_b = (self.gyro.mean(edges) - bias.gyroscope()) @ self.R_b_imu.T
        coupling = CoriolisCoupling(masses_b=self.masses_b, omega_b=omega_b)
        scales = self.model_scales_keys()
        keys_i, keys_j = KeyframeKeys.at(i), KeyframeKeys.at(j)
        dt_s = (t_j - t_i) * _S_PER_NS
        out = []
        for column, axis in enumerate(self.axes):
            factor = hydrodynamic_speed_factor(
                keys_i,
                keys_j,
                ThrustSegments(durations_s=durations_s, force_n=forces[:, column]),
                self.axis_params[axis],
                sigma=self.axis_noise[axis] * math.sqrt(dt_s),
                axis=axis,
                scales_key=scales.get(axis),
                drag_scale=self.axis_models[axis].scales[0],
                thrust_scale=self.axis_models[axis].scales[1],
                coriolis=coupling,
                max_step_s=self.options.model_step_s,
                fins=self.fin_terms.forcing(int(axis), edges, omega_b),
            )
            kind = FactorKind.SURGE if axis is Axis.SURGE else FactorKind.SWAY
            out.append(TaggedFactor(kind, j, factor))
        return out
