"""A verdict on every result, from the estimate against its own inputs (no ground truth).

A recording with one convention wrong (a gyro in deg/s, a DVL mounted another
way, pressure in kPa read as Pa) gives an estimate that disagrees with its own
sensors. :func:`judge` measures that disagreement the same way for every
estimator and returns ``ok``, ``suspect`` or ``failed`` with one
:class:`Reason` per problem, naming the likely cause and the fix. Checks, each
only where its inputs were used:

- ``dvl_rejected``: fraction of the evaluated DVL reports the estimator rejected
  (its innovation gate or robust kernel; ``InnovationStatus.GATED``). Over
  :data:`DVL_REJECTED_SUSPECT` suspect, over :data:`DVL_REJECTED_FAILED` (more
  than half) failed: never ``ok``.
- ``<sensor>_nis``: mean NIS of the fused DVL, magnetometer and depth
  measurements over its expectation (``nis_dof``); above
  :data:`NIS_RATIO_SUSPECT` the noise of that sensor, or of the IMU that
  predicts it, looks ``sqrt(ratio)`` times too small.
- ``speed_ratio``: speed over ground of the trajectory (central differences of
  ``p_n`` over ``2 h`` = 1 s) summed over the moving DVL reports, over the DVL's
  measured speed ``|v_dvl|`` (a norm: independent of the DVL's mounting) summed
  over the same reports; outside ``[1/SPEED_RATIO_FAILED, SPEED_RATIO_FAILED]``
  failed, outside the suspect band suspect. Only where the DVL was fused.
- ``gyro_field_scale``: the rotation of the magnetometer's field in the body frame
  against the rotation the gyro integrates (:func:`_heading`); a scale far from 1
  is a unit or sign error of the gyro (``1/57.3``: deg/s read as rad/s), and the
  attitude is then not trusted for the depth check. Only where the magnetometer
  was fused.
- ``gyro_ahrs_scale``: where an AHRS was fused, its heading changes against the
  gyro's (:mod:`smoother.evaluation.ahrs_consistency`), the same causes as the
  magnetometer's.
- ``depth_scale``: the measured depth change against the DVL's vertical
  velocity (rotated into NED with the estimated attitude) integrated over the
  same 10 s windows, fitted as a scale over the windows in which the DVL says the
  vehicle dived or climbed at least ``_MIN_WINDOW_DIVE_M``; far from 1 is a pressure
  unit error (the fix names the unit that brings it to 1).
- ``dvl_boresight_deg``, ``<axis>_thrust_scale``: where the estimator calibrates them
  (the smoother's ``calibration``), a DVL boresight beyond 3 times its prior sigma
  (the mounting is off by more than a misalignment) and a hydrodynamic model whose
  thrust or drag scale came out not positive (failed) or outside
  ``[1/MODEL_SCALE_SUSPECT, MODEL_SCALE_SUSPECT]`` (suspect).
- ``dvl_mounting_deg``: only when a DVL check above is not ``ok`` or the DVL's NIS
  exceeds :data:`DVL_NIS_DIAGNOSE` times its expectation (the quick fit costs about 0.2 ms
  per second of mission), the DVL's rotation fitted from the IMU
  and the DVL alone (:func:`smoother.bag.dvl_mounting.fit_dvl_mounting`, its quick fit)
  against the
  configured one; further than ``FAIL_DEG`` failed, beyond its own 3 sigma suspect, with
  the mounting to set.
- ``gyro_noise``, ``accel_noise``: the IMU's per-sample noise measured from its own
  samples over the configured one (:func:`smoother.evaluation.noise.measured_imu_noise`);
  above :data:`IMU_NOISE_SUSPECT` the configured IMU noise is too small for this
  recording (a datasheet figure on a vehicle that vibrates or rolls in waves).
- ``depth_residual_m``: median ``|depth - (p_n_z + (R_nb t_b_depth)_z)|``; and
  ``depth_max_m``: a whole mission within :data:`SHALLOW_M` of the surface is suspect
  (kPa or bar read as Pa), unless the vehicle really stayed at the surface.

Frames: NED ``n``, FRD ``b``; angles in rad inside, degrees in messages.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from smoother.bag.dvl_mounting import (
    FAIL_DEG,
    NoiseModel,
    configured_fits,
    explains_data,
    fit_dvl_mounting,
    mounting_fix,
    rotation_error_deg,
)
from smoother.config.model import Config
from smoother.config.units import Quantity, unit_factor
from smoother.estimate import Estimate, EstimatorOptions, InnovationLog, InnovationStatus
from smoother.evaluation.ahrs_consistency import gyro_ahrs_scale
from smoother.evaluation.noise import measured_imu_noise
from smoother.quaternions import to_rotation_matrices
from smoother.rotations import rpy_to_R, so3_log
from smoother.streams import SensorData

FloatArray = NDArray[np.float64]

DVL_REJECTED_SUSPECT = 0.2
DVL_REJECTED_FAILED = 0.5
NIS_RATIO_SUSPECT = 25.0
SPEED_RATIO_SUSPECT = 1.15
SPEED_RATIO_FAILED = 1.5
HEADING_SCALE_FAILED = 0.25  # |k - 1|
DEPTH_SCALE_FAILED = 0.5  # |k - 1|
DEPTH_RESIDUAL_SUSPECT_M = 0.5
DEPTH_RESIDUAL_FAILED_M = 2.0
BORESIGHT_PRIOR_SIGMAS = 3.0
DVL_NIS_DIAGNOSE = 5.0
IMU_NOISE_SUSPECT = 3.0
MODEL_SCALE_SUSPECT = 2.0
SHALLOW_M = 0.3  # a whole mission within this of the surface: the pressure unit?

_WINDOW_NS = 10_000_000_000
_MIN_TURN_RAD = math.radians(90.0)  # total rotation needed to judge the gyro's scale
_FIELD_WINDOW_S = 0.5
_FIELD_WINDOW_RAD = 0.2
_MIN_VERTICAL_M = 2.0  # total vertical travel needed to judge the depth's scale
#: A 10 s window counts for the depth's scale when the DVL says the vehicle dived or climbed
#: this much in it (2 cm/s): the integrated noise and a pitch bias of the DVL stay below.
_MIN_WINDOW_DIVE_M = 0.2
_MOVING_M_S = 0.1
_HALF_SPAN_NS = 500_000_000
_DEG_PER_RAD = math.degrees(1.0)
_NIS_SENSORS = {"dvl": "DVL", "mag": "magnetometer", "depth": "depth sensor", "ahrs": "AHRS"}
#: Checks whose failure makes the DVL's mounting worth fitting from the data.
_DVL_CHECKS = frozenset(
    {"dvl_rejected", "dvl_nis", "speed_ratio", "dvl_boresight", "surge_model", "sway_model"}
)


class Status(StrEnum):
    """The verdict, from best to worst."""

    OK = "ok"
    SUSPECT = "suspect"
    FAILED = "failed"


_RANK = {Status.OK: 0, Status.SUSPECT: 1, Status.FAILED: 2}


@dataclass(frozen=True)
class Reason:
    """One disagreement: the check, how bad, what was measured, the likely cause and fix."""

    check: str
    status: Status
    finding: str
    cause: str

    def line(self) -> str:
        """One line for stderr: ``suspect: <finding>: <cause>``."""
        return f"{self.status.value}: {self.finding}: {self.cause}"

    def to_json(self) -> dict[str, str]:
        """The reason as summary.json records it."""
        return {
            "check": self.check,
            "status": self.status.value,
            "finding": self.finding,
            "cause": self.cause,
        }


@dataclass(frozen=True)
class Verdict:
    """The verdict on one result, its reasons, and every measured check value."""

    status: Status
    reasons: tuple[Reason, ...] = ()
    checks: Mapping[str, float | None] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """``{"status", "reasons", "checks"}`` for summary.json."""
        return {
            "status": self.status.value,
            "reasons": [r.to_json() for r in self.reasons],
            "checks": dict(self.checks),
        }


def judge(
    estimate: Estimate, data: SensorData, config: Config, options: EstimatorOptions
) -> Verdict:
    """The verdict on ``estimate`` against ``data`` (module docstring)."""
    checks: dict[str, float | None] = {}
    reasons: list[Reason] = []
    if len(estimate) < 2:
        reason = Reason("outputs", Status.FAILED, f"{len(estimate)} output rows", "too little data")
        return Verdict(Status.FAILED, (reason,), {"outputs": float(len(estimate))})
    R_nb_out = to_rotation_matrices(estimate.q_nb_wxyz)
    dvl_log = estimate.innovations.get("dvl")
    dvl_fused = dvl_log is not None and _evaluated(dvl_log).any()
    mag_log = estimate.innovations.get("mag")
    mag_fused = mag_log is not None and _evaluated(mag_log).any()
    if dvl_log is not None and dvl_fused:
        reasons += _dvl_rejections(dvl_log, checks)
    paper_mode = estimate.summary.get("mode") == "paper"
    for sensor, log in estimate.innovations.items():
        if sensor in _NIS_SENSORS:
            reasons += _nis(sensor, log, checks, paper_mode=paper_mode)
    if dvl_fused:
        reasons += _speed(estimate, data, options, checks)
    reasons += _calibration(estimate.summary.get("calibration"), checks)
    dvl_nis = checks.get("dvl_nis")
    if any(r.check in _DVL_CHECKS for r in reasons) or (
        dvl_nis is not None and dvl_nis > DVL_NIS_DIAGNOSE
    ):
        reasons += _mounting(data, config, checks)
    attitude_trusted = True
    reasons += _imu_noise(data, config, checks)
    if mag_fused:
        heading = _heading(data, config, checks)
        attitude_trusted = not heading
        reasons += heading
    ahrs_log = estimate.innovations.get("ahrs")
    if ahrs_log is not None and _evaluated(ahrs_log).any():
        rotation = _ahrs_rotation(estimate, data, config, checks)
        attitude_trusted = attitude_trusted and not rotation
        reasons += rotation
    reasons += _depth(estimate, R_nb_out, data, config, checks, attitude_trusted=attitude_trusted)
    worst = max((r.status for r in reasons), key=_RANK.__getitem__, default=Status.OK)
    return Verdict(worst, tuple(reasons), checks)


def _evaluated(log: InnovationLog) -> NDArray[np.bool_]:
    result: NDArray[np.bool_] = (log.status == InnovationStatus.FUSED) | (
        log.status == InnovationStatus.GATED
    )
    return result


_MOUNTING_FIX = (
    "the DVL's mounting or unit is likely wrong, or its noise too small: `hydronav inspect "
    "BAG --config CFG` fits the DVL's rotation from the data and proposes "
    "[sensors.dvl] mounting"
)


def _dvl_rejections(log: InnovationLog, checks: dict[str, float | None]) -> list[Reason]:
    evaluated = _evaluated(log)
    rejected = float(np.count_nonzero(log.status == InnovationStatus.GATED) / evaluated.sum())
    checks["dvl_rejected"] = rejected
    if rejected <= DVL_REJECTED_SUSPECT:
        return []
    status = Status.FAILED if rejected > DVL_REJECTED_FAILED else Status.SUSPECT
    finding = f"{rejected:.0%} of {int(evaluated.sum())} DVL reports rejected as outliers"
    return [Reason("dvl_rejected", status, finding, _MOUNTING_FIX)]


def _nis(
    sensor: str, log: InnovationLog, checks: dict[str, float | None], *, paper_mode: bool
) -> list[Reason]:
    fused = log.status == InnovationStatus.FUSED
    nis = log.nis[fused]
    nis = nis[np.isfinite(nis)]
    if nis.shape[0] == 0:
        return []
    ratio = float(np.mean(nis) / log.nis_dof)
    checks[f"{sensor}_nis"] = ratio
    if ratio <= NIS_RATIO_SUSPECT:
        return []
    name = _NIS_SENSORS[sensor]
    finding = (
        f"{name} residuals {ratio:.0f} times their expected NIS ({log.nis_dof}): the "
        f"{name}'s or the IMU's noise looks {math.sqrt(ratio):.0f} times too small"
    )
    cause = (
        "a unit, mounting or time offset of the " + name + " (see the other reasons), or "
        "noise set from a datasheet; the IMU noise densities in [sensors.imu] or the "
        f"{name}'s noise in the configuration"
    )
    if paper_mode:
        cause = (
            "the paper's filter has no IMU bias states, so a turn-on bias shows in the "
            "residuals: --extended estimates them"
        )
    return [Reason(f"{sensor}_nis", Status.SUSPECT, finding, cause)]


def _calibration(calibration: Any, checks: dict[str, float | None]) -> list[Reason]:
    """The estimator's own calibration (the smoother's): DVL boresight and model scales."""
    if not isinstance(calibration, Mapping):
        return []
    reasons: list[Reason] = []
    boresight = calibration.get("dvl_boresight")
    if isinstance(boresight, Mapping):
        angle = math.degrees(float(np.linalg.norm(_rotation_vector(boresight["rpy_deg"]))))
        checks["dvl_boresight_deg"] = angle
        limit = BORESIGHT_PRIOR_SIGMAS * float(boresight["prior_sigma_deg"])
        if angle > limit:
            finding = (
                f"the DVL boresight estimated online is {angle:.1f} deg (prior "
                f"{boresight['prior_sigma_deg']:.1f} deg): more than a misalignment"
            )
            cause = "the configured DVL mounting is wrong (see dvl_mounting, or `hydronav inspect`)"
            reasons.append(Reason("dvl_boresight", Status.FAILED, finding, cause))
    for axis in ("surge", "sway"):
        model = calibration.get(f"{axis}_model")
        if not isinstance(model, Mapping):
            continue
        thrust, drag = float(model["thrust_scale"]), float(model["drag_scale"])
        checks[f"{axis}_thrust_scale"] = thrust
        if thrust > 0 and drag > 0 and max(thrust, 1 / thrust) <= MODEL_SCALE_SUSPECT:
            continue
        status = Status.FAILED if thrust <= 0 or drag <= 0 else Status.SUSPECT
        finding = (
            f"the {axis} model's thrust scale came out {thrust:.2f} and its drag scale "
            f"{drag:.2f} (identified model: 1)"
        )
        cause = (
            "the DVL's mounting (a yaw of 180 deg reverses the speed), the thrusters' "
            "directions or input units in [vehicle], or a vehicle model far from this one"
        )
        reasons.append(Reason(f"{axis}_model", status, finding, cause))
    return reasons


def _rotation_vector(rpy_deg: Any) -> FloatArray:
    R = rpy_to_R(*np.radians(np.asarray(rpy_deg, dtype=np.float64)))
    return so3_log(R)


def _mounting(data: SensorData, config: Config, checks: dict[str, float | None]) -> list[Reason]:
    """The DVL's rotation fitted from the IMU and the DVL against the configured one."""
    spec = config.sensors.dvl
    if data.dvl is None or spec is None:
        return []
    imu = config.sensors.imu.mounting
    fit = fit_dvl_mounting(
        data.imu,
        data.dvl,
        R_b_imu=imu.R_b_s,
        t_b_imu=imu.t_b_s,
        t_b_dvl=spec.mounting.t_b_s,
        noise=NoiseModel.of(config.sensors.imu, spec.noise_sigma),
        configured=spec.mounting.R_b_s,
        quick=True,
    )
    if fit is None:
        return []
    apart = rotation_error_deg(spec.mounting.R_b_s, fit.R_b_dvl)
    checks["dvl_mounting_deg"] = apart
    if not explains_data(fit):
        return []  # its angles check nothing (the other checks name the trouble)
    finite = fit.sigma_deg[np.isfinite(fit.sigma_deg)]
    tolerance = max(1.0, 3.0 * float(np.max(finite)) if finite.size else FAIL_DEG)
    if apart <= tolerance or configured_fits(fit):
        return []
    status = Status.FAILED if apart > FAIL_DEG else Status.SUSPECT
    finding = f"the DVL's rotation fitted from IMU and DVL is {apart:.1f} deg from the configured"
    return [Reason("dvl_mounting", status, finding, mounting_fix(fit, spec.mounting))]


def _imu_noise(data: SensorData, config: Config, checks: dict[str, float | None]) -> list[Reason]:
    """The IMU's noise measured from its samples against the configured densities."""
    measured = measured_imu_noise(data.imu, config)
    if measured is None:
        return []
    reasons: list[Reason] = []
    for name, ratio, key in (
        ("gyro", measured[0], "gyro_noise"),
        ("accelerometer", measured[1], "accel_noise"),
    ):
        checks[f"{key}"] = ratio
        if ratio <= IMU_NOISE_SUSPECT:
            continue
        finding = f"the {name}'s sample-to-sample noise is {ratio:.1f} times its configured density"
        cause = (
            f"the configured noise is too small for this recording: raise [sensors.imu] {key} "
            f"density {ratio:.0f} times, or run with --adapt-noise"
        )
        if key == "gyro_noise" and abs(ratio / _DEG_PER_RAD - 1.0) < 0.2:
            cause = 'the gyroscope likely publishes deg/s: set [topics.imu] gyro_unit = "deg/s"'
        reasons.append(Reason(key, Status.SUSPECT, finding, cause))
    return reasons


def _interp_rows(t_ns: NDArray[np.int64], t_ref: NDArray[np.int64], rows: FloatArray) -> FloatArray:
    x = (t_ns - t_ref[0]).astype(np.float64)
    xp = (t_ref - t_ref[0]).astype(np.float64)
    return np.stack([np.interp(x, xp, rows[:, i]) for i in range(rows.shape[1])], axis=1)


def _speed(
    estimate: Estimate,
    data: SensorData,
    options: EstimatorOptions,
    checks: dict[str, float | None],
) -> list[Reason]:
    dvl = data.dvl
    if dvl is None:
        return []
    t0, t1 = int(estimate.t_ns[0]) + _HALF_SPAN_NS, int(estimate.t_ns[-1]) - _HALF_SPAN_NS
    use = (
        dvl.valid
        & ~dvl.in_outages(data.t_start_ns, options.dvl_outages_s)
        & (dvl.t_ns >= t0)
        & (dvl.t_ns <= t1)
    )
    speed_dvl = np.zeros(len(dvl))
    speed_dvl[use] = np.linalg.norm(dvl.v_dvl[use], axis=1)  # only valid reports are bounded
    use &= speed_dvl > _MOVING_M_S
    if np.count_nonzero(use) < 10:
        return []
    t = dvl.t_ns[use]
    ahead = _interp_rows(t + _HALF_SPAN_NS, estimate.t_ns, estimate.p_n)
    behind = _interp_rows(t - _HALF_SPAN_NS, estimate.t_ns, estimate.p_n)
    speed_track = np.linalg.norm(ahead - behind, axis=1) / (2 * _HALF_SPAN_NS * 1e-9)
    ratio = float(np.sum(speed_track) / np.sum(speed_dvl[use]))
    checks["speed_ratio"] = ratio
    spread = max(ratio, 1.0 / ratio) if ratio > 0 else math.inf
    if spread <= SPEED_RATIO_SUSPECT:
        return []
    status = Status.FAILED if spread > SPEED_RATIO_FAILED else Status.SUSPECT
    finding = (
        f"the trajectory's speed over ground is {ratio:.2f} times the DVL's measured speed "
        f"({np.mean(speed_track):.2f} against {np.mean(speed_dvl[use]):.2f} m/s)"
    )
    cause = (
        "the estimate does not follow its DVL: a gyro or accelerometer unit (see the gyro "
        "check), the DVL's mounting, or DVL reports rejected"
    )
    return [Reason("speed_ratio", status, finding, cause)]


def _nearest_rows(t_ns: NDArray[np.int64], t_ref: NDArray[np.int64]) -> NDArray[np.intp]:
    right = np.clip(np.searchsorted(t_ref, t_ns), 1, t_ref.shape[0] - 1)
    left = right - 1
    closer_left = (t_ns - t_ref[left]) < (t_ref[right] - t_ns)
    result: NDArray[np.intp] = np.where(closer_left, left, right)
    return result


def _tilt(R_nb: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Roll and pitch (rad, ZYX Euler) of ``R_nb`` (N, 3, 3)."""
    roll = np.arctan2(R_nb[:, 2, 1], R_nb[:, 2, 2])
    pitch = -np.arcsin(np.clip(R_nb[:, 2, 0], -1.0, 1.0))
    return roll, pitch


def _windows(t_start: int, t_end: int) -> NDArray[np.int64]:
    count = (t_end - t_start) // _WINDOW_NS
    return t_start + _WINDOW_NS * np.arange(count + 1, dtype=np.int64)


def _heading(data: SensorData, config: Config, checks: dict[str, float | None]) -> list[Reason]:
    """The gyro against the rotation of the magnetometer's field in the body frame.

    A field fixed in NED seen from a rotating body changes as ``dm_b/dt = -omega_b x m_b``.
    Over :data:`_FIELD_WINDOW_S` windows the gyro's integrated rotation ``theta`` predicts
    ``dm_pred = Exp(-theta) m_0 - m_0 ~ -theta x m_0 + 1/2 theta x (theta x m_0)`` (body
    axes, the calibrated field ``m_0`` at the window's start); the scale of the field's
    change against the gyro's, fitted with the gyro's noise on the regressor's side,
    ``k = (sum |dm|^2 - 6 n sigma_m^2) / sum <dm, dm_pred>`` (``n`` windows, ``sigma_m`` the
    magnetometer's configured noise: its share of ``|dm|^2`` taken out), is 1 for
    consistent sensors, whatever the attitude estimate: ``1/57.3`` for a gyro in deg/s
    read as rad/s, -1 for opposite yaw conventions. Windows, not consecutive samples: the
    field's change grows with the window while the magnetometer's noise does not; a window
    is shortened (to one sample at the least) where the gyro's fast rotations (90th
    percentile) would turn more than :data:`_FIELD_WINDOW_RAD` in it, so
    the second-order prediction holds even for a gyro 57 times too large.
    """
    mag, spec = data.mag, config.sensors.mag
    if mag is None or spec is None or len(mag) < 10 or len(data.imu) < 10:
        return []
    imu_t = data.imu.t_ns
    inside = (mag.t_ns >= imu_t[0]) & (mag.t_ns <= imu_t[-1])
    if np.count_nonzero(inside) < 10:
        return []
    t_mag = mag.t_ns[inside]
    m_b = np.linalg.solve(spec.soft_iron, (mag.m_mag[inside] - spec.hard_iron).T).T
    m_b = m_b @ spec.mounting.R_b_s.T
    omega_b = data.imu.omega_imu @ config.sensors.imu.mounting.R_b_s.T
    angle = _integral(imu_t, omega_b)
    x_imu = (imu_t - imu_t[0]).astype(np.float64)
    x_mag = (t_mag - imu_t[0]).astype(np.float64)
    per_sample = np.diff(
        np.stack([np.interp(x_mag, x_imu, angle[:, i]) for i in range(3)], axis=1), axis=0
    )
    fast = float(np.percentile(np.linalg.norm(per_sample, axis=1), 90))
    longest = max(1, round(_FIELD_WINDOW_S / (float(np.median(np.diff(t_mag))) * 1e-9)))
    step = int(np.clip(_FIELD_WINDOW_RAD / fast, 1, longest)) if fast > 0 else longest
    at = np.arange(0, t_mag.shape[0], step)
    x_mag = x_mag[at]
    m_0 = m_b[at][:-1]
    theta = np.diff(
        np.stack([np.interp(x_mag, x_imu, angle[:, i]) for i in range(3)], axis=1), axis=0
    )
    first = np.cross(theta, m_0)
    dm_pred = -first + 0.5 * np.cross(theta, first)
    dm_obs = np.diff(m_b[at], axis=0)
    field = float(np.median(np.linalg.norm(m_b, axis=1)))
    turned = float(np.sum(np.linalg.norm(dm_pred, axis=1)) / field) if field > 0 else 0.0
    observed = float(np.sum(dm_obs * dm_obs)) - 6.0 * dm_obs.shape[0] * spec.noise_sigma**2
    k = float(observed / np.sum(dm_obs * dm_pred)) if turned >= _MIN_TURN_RAD else None
    checks["gyro_field_scale"] = k
    if k is None or abs(k - 1.0) <= HEADING_SCALE_FAILED:
        return []
    finding = (
        f"the magnetometer's field rotates {k:.3g} times as fast as the gyro says "
        f"(over {math.degrees(turned):.0f} deg of rotation)"
    )
    return [Reason("gyro_field_scale", Status.FAILED, finding, _gyro_cause(k))]


def _ahrs_rotation(
    estimate: Estimate, data: SensorData, config: Config, checks: dict[str, float | None]
) -> list[Reason]:
    """The gyro against the AHRS's own heading changes
    (:func:`smoother.evaluation.ahrs_consistency.gyro_ahrs_scale`)."""
    k, turned = gyro_ahrs_scale(data, config, estimate.t_ns, estimate.q_nb_wxyz)
    checks["gyro_ahrs_scale"] = k
    if k is None or abs(k - 1.0) <= HEADING_SCALE_FAILED:
        return []
    finding = (
        f"the AHRS's heading turns {k:.3g} times as fast as the gyro says "
        f"(over {math.degrees(turned):.0f} deg of turning)"
    )
    cause = _gyro_cause(k).replace("magnetometer", "AHRS")
    if abs(k + 1.0) < 0.25:
        cause += " (and the AHRS topic's convention and [sensors.ahrs] mounting)"
    return [Reason("gyro_ahrs_scale", Status.FAILED, finding, cause)]


def _integral(t_ns: NDArray[np.int64], rate: FloatArray) -> FloatArray:
    """Cumulative trapezoidal integral of ``rate`` (N, ...) over ``t_ns``, 0 at the start."""
    dt = np.diff(t_ns) * 1e-9
    steps = 0.5 * (rate[1:] + rate[:-1]) * dt.reshape(-1, *([1] * (rate.ndim - 1)))
    return np.concatenate([np.zeros_like(rate[:1]), np.cumsum(steps, axis=0)])


def _scale_check(
    name: str,
    observed: FloatArray,
    predicted: FloatArray,
    *,
    enough: bool,
    checks: dict[str, float | None],
) -> float | None:
    """The least-squares scale ``k = sum(observed * predicted) / sum(predicted^2)``, recorded
    as ``checks[name]``; ``None`` (recorded too) when the data do not excite it."""
    k = float(np.sum(observed * predicted) / np.sum(predicted * predicted)) if enough else None
    checks[name] = k
    return k


def _gyro_cause(k: float) -> str:
    if abs(k * _DEG_PER_RAD - 1.0) < 0.2:
        return 'the gyroscope publishes deg/s: set [topics.imu] gyro_unit = "deg/s"'
    if abs(k / _DEG_PER_RAD - 1.0) < 0.2:
        return 'the gyroscope publishes rad/s: set [topics.imu] gyro_unit = "rad/s"'
    if abs(k + 1.0) < 0.25:
        return (
            "the gyro's and the magnetometer's yaw axes have opposite signs: check each topic's "
            "convention (enu-flu or ned-frd) and the IMU and magnetometer mountings"
        )
    return (
        "a gyro scale or a magnetometer calibration: check the gyro's unit, then the "
        "magnetometer's hard and soft iron"
    )


def _depth(
    estimate: Estimate,
    R_nb_out: FloatArray,
    data: SensorData,
    config: Config,
    checks: dict[str, float | None],
    *,
    attitude_trusted: bool,
) -> list[Reason]:
    """The depth residual, and (with a trusted attitude) the depth's scale against the DVL."""
    depth, spec = data.depth, config.sensors.depth
    if depth is None or spec is None or len(depth) < 10:
        return []
    inside = (depth.t_ns >= estimate.t_ns[0]) & (depth.t_ns <= estimate.t_ns[-1])
    if np.count_nonzero(inside) < 10:
        return []
    t = depth.t_ns[inside]
    p_n = _interp_rows(t, estimate.t_ns, estimate.p_n)
    R_nb = R_nb_out[_nearest_rows(t, estimate.t_ns)]
    predicted = p_n[:, 2] + (R_nb @ spec.mounting.t_b_s)[:, 2]
    median = float(np.median(np.abs(depth.depth[inside] - predicted)))
    checks["depth_residual_m"] = median
    reasons: list[Reason] = []
    if median > DEPTH_RESIDUAL_SUSPECT_M:
        status = Status.FAILED if median > DEPTH_RESIDUAL_FAILED_M else Status.SUSPECT
        finding = f"the estimated depth is {median:.2f} m (median) from the depth sensor's"
        cause = "the depth sensor's unit, atmospheric pressure or water density, or its lever arm"
        reasons.append(Reason("depth_residual", status, finding, cause))
    deepest = float(np.max(np.abs(depth.depth[inside])))
    checks["depth_max_m"] = deepest
    if deepest < SHALLOW_M:
        finding = f"the depth sensor never read more than {deepest * 100:.1f} cm"
        cause = (
            "if the vehicle dived, the pressure unit is wrong (kPa or bar read as Pa): set "
            "[topics.depth] unit; `hydronav inspect` proposes the unit that gives a plausible depth"
        )
        reasons.append(Reason("depth_shallow", Status.SUSPECT, finding, cause))
    if not attitude_trusted:
        checks["depth_scale"] = None
        return reasons
    return reasons + _depth_scale(data, R_nb_out, estimate, config, checks)


def _depth_scale(
    data: SensorData,
    R_nb_out: FloatArray,
    estimate: Estimate,
    config: Config,
    checks: dict[str, float | None],
) -> list[Reason]:
    dvl, depth, dvl_spec = data.dvl, data.depth, config.sensors.dvl
    if dvl is None or depth is None or dvl_spec is None:
        return []
    valid = dvl.valid
    if np.count_nonzero(valid) < 10:
        return []
    t_dvl = dvl.t_ns[valid]
    t_lo = max(int(estimate.t_ns[0]), int(t_dvl[0]), int(depth.t_ns[0]))
    t_hi = min(int(estimate.t_ns[-1]), int(t_dvl[-1]), int(depth.t_ns[-1]))
    edges = _windows(t_lo, t_hi)
    if edges.shape[0] < 3:
        return []
    R_nb = R_nb_out[_nearest_rows(t_dvl, estimate.t_ns)]
    v_b = dvl.v_dvl[valid] @ dvl_spec.mounting.R_b_s.T
    v_down = np.einsum("nj,nj->n", R_nb[:, 2, :], v_b)
    x0 = float(t_dvl[0])
    z_dvl = _integral(t_dvl, v_down)
    d_dvl = np.diff(np.interp(edges - x0, (t_dvl - x0).astype(np.float64), z_dvl))
    d_depth = np.diff(np.interp(edges - x0, (depth.t_ns - x0).astype(np.float64), depth.depth))
    moving = np.abs(d_dvl) >= _MIN_WINDOW_DIVE_M  # a dive or climb, not the DVL's noise or bias
    travelled = float(np.sum(np.abs(d_dvl[moving])))
    k = _scale_check(
        "depth_scale",
        d_depth[moving],
        d_dvl[moving],
        enough=travelled >= _MIN_VERTICAL_M,
        checks=checks,
    )
    if k is None or abs(k - 1.0) <= DEPTH_SCALE_FAILED:
        return []
    finding = (
        f"the depth sensor's depth changes {k:.3g} times what the DVL's vertical velocity "
        f"integrates to ({travelled:.1f} m of vertical travel)"
    )
    return [Reason("depth_scale", Status.FAILED, finding, _pressure_cause(k, config))]


def _pressure_cause(k: float, config: Config) -> str:
    unit = config.topics["depth"].unit if "depth" in config.topics else None
    configured = unit_factor(Quantity.PRESSURE, unit or "Pa")
    if configured is not None and k > 0:
        candidates = {"Pa": 1.0, "hPa": 100.0, "kPa": 1e3, "bar": 1e5}
        best = min(candidates, key=lambda u: abs(math.log(candidates[u] / (configured / k))))
        if best != (unit or "Pa") and abs(math.log(candidates[best] * k / configured)) < 0.3:
            return f'the pressure is in {best}: set [topics.depth] unit = "{best}"'
    return "the depth sensor's unit, or the DVL's mounting (its vertical axis)"
