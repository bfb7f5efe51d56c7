"""Sensor synthesis: the measurements of each sensor at its own instants, chunk by chunk.

Values come from the RK4 truth: IMU and magnetometer samples sit on
integration grid points (exact truth, with the accelerations of the
integrator's first RK4 stage); DVL and depth instants fall between grid
points and use :meth:`Truth.at` (linear in velocity and position, slerp in
attitude). The models are those of :mod:`smoother.sensors` (paper eqs.
32-35) plus the errors of :mod:`smoother.simulate.sensor_errors`.

All values here are in hydronav conventions (sensor frames with FRD axes,
SI units); conversion to ROS conventions happens in
:mod:`smoother.simulate.messages`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smoother import quaternions, sensors
from smoother.config.model import Config, DepthSpec, DvlSpec, MagSpec, Mounting
from smoother.errors import ScenarioError
from smoother.rotations import R_to_quat_wxyz
from smoother.simulate.ahrs import AhrsSynthesizer
from smoother.simulate.dvl_dr import DeadReckoner, DeadReckoning
from smoother.simulate.options import DvlMessage
from smoother.simulate.recording_options import STANDARD_RECORDING, AhrsErrors, Recording
from smoother.simulate.seabed import BEAM_DROPOUT_PROBABILITY, Seabed, beam_echoes
from smoother.simulate.sensor_errors import (
    DvlPingProcess,
    DvlStatus,
    ErrorLevels,
    ErrorStreams,
    HeadingDrift,
    ImuErrors,
    TransportDelays,
    dvl_misalignment,
    dvl_scale_error,
    misalignment_matrix,
)
from smoother.simulate.timing import Timing, period_ns
from smoother.simulate.truth import Truth

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

#: The DVL's own attitude (its dead reckoning's): a gyro-held heading that wanders by a
#: degree over minutes and starts 2 deg off, true north.
DVL_AHRS_ERRORS = AhrsErrors(
    roll_pitch_sigma_deg=0.1,
    heading_sigma_deg=0.1,
    heading_wander_deg=1.0,
    heading_wander_s=300.0,
    heading_bias_deg=2.0,
    north="true",
)


def field_declination_rad(field_n: FloatArray) -> float:
    """Azimuth (rad, east of north) of the horizontal part of the NED field ``field_n``."""
    return float(np.arctan2(field_n[1], field_n[0]))


_INVALID_VELOCITY_SIGMA = 0.05  # m/s, what an unlocked DVL still reports


@dataclass(frozen=True)
class ImuChunk:
    """IMU samples: specific force, rate, the true biases (IMU frame), log times.

    ``q_nimu_wxyz``: the true orientation of the IMU frame in NED (for a
    recording whose IMU message carries one); ``q_ahrs_wxyz``: the simulated AHRS's
    report of it in its own reference frame (:mod:`smoother.simulate.ahrs`), when the
    recording carries the AHRS.
    """

    t_ns: Int64Array
    log_ns: Int64Array
    f_imu: FloatArray
    omega_imu: FloatArray
    gyro_bias: FloatArray
    accel_bias: FloatArray
    q_nimu_wxyz: FloatArray
    q_ahrs_wxyz: FloatArray | None = None


@dataclass(frozen=True)
class MagChunk:
    """Magnetometer samples (T, magnetometer frame) and their log times."""

    t_ns: Int64Array
    log_ns: Int64Array
    m_mag: FloatArray


@dataclass(frozen=True)
class DvlChunk:
    """DVL reports that produce a message (valid, outliers and flagged invalid ones).

    ``v_dvl`` m/s in the DVL frame; ``valid`` the driver's flag; ``altitude``
    m (NaN when invalid); ``beam_ranges`` (N, 4) m (NaN for a beam without
    bottom); ``beam_velocities`` (N, 4) m/s along each beam; ``fom`` figure of
    merit (m/s); ``since_last_ms`` time since the previous report; ``dead_reckoning``:
    the DVL's own dead reckoning at the reports (dvl_msgs recordings).
    """

    t_ns: Int64Array
    log_ns: Int64Array
    v_dvl: FloatArray
    valid: BoolArray
    altitude: FloatArray
    beam_ranges: FloatArray
    beam_velocities: FloatArray
    fom: FloatArray
    since_last_ms: FloatArray
    dead_reckoning: DeadReckoning | None = None


@dataclass(frozen=True)
class DepthChunk:
    """Pressure samples (Pa, absolute) and the depth (m) they give."""

    t_ns: Int64Array
    log_ns: Int64Array
    pressure: FloatArray
    depth: FloatArray


@dataclass(frozen=True)
class CommandChunk:
    """Thruster commands: command time, log time, inputs (one column per thruster)."""

    t_ns: Int64Array
    log_ns: Int64Array
    u: FloatArray


@dataclass(frozen=True)
class SensorChunk:
    """Everything the sensors produced over one truth chunk."""

    imu: ImuChunk
    mag: MagChunk
    dvl: DvlChunk
    depth: DepthChunk
    commands: CommandChunk


def _rate_ratio(imu_rate_hz: float, mag_rate_hz: float) -> int:
    """IMU samples per magnetometer sample; ScenarioError unless a whole number."""
    ratio = imu_rate_hz / mag_rate_hz
    if mag_rate_hz <= 0.0 or ratio < 1.0 or abs(ratio - round(ratio)) > 1e-9:
        raise ScenarioError(
            f"sensors.magnetometer: rate_hz {mag_rate_hz:g} must divide the IMU rate "
            f"{imu_rate_hz:g} Hz (the simulator samples it on IMU instants)"
        )
    return round(ratio)


def required_sensors(config: Config) -> tuple[MagSpec, DvlSpec, DepthSpec]:
    """The magnetometer, DVL and depth specs; ScenarioError naming any that is missing."""
    s = config.sensors
    if s.mag is None or s.dvl is None or s.depth is None:
        missing = [
            n for n, v in (("magnetometer", s.mag), ("dvl", s.dvl), ("depth", s.depth)) if v is None
        ]
        raise ScenarioError(
            f"configuration lacks [sensors.{'], [sensors.'.join(missing)}]: the simulator "
            "synthesises IMU, magnetometer, DVL, depth and thruster inputs and needs them all"
        )
    return s.mag, s.dvl, s.depth


class SensorSynthesizer:
    """Turns consecutive truth chunks into sensor chunks (stateful: biases, DVL gaps).

    ``dvl_message`` decides what an invalid report becomes: a flagged A50
    message, or no twist message at all. ``outages_s`` are DVL outage segments
    in seconds from the mission start.
    """

    def __init__(
        self,
        config: Config,
        timing: Timing,
        seabed: Seabed,
        *,
        levels: ErrorLevels,
        delays: TransportDelays,
        streams: ErrorStreams,
        dvl_message: DvlMessage,
        outages_s: tuple[tuple[float, float], ...],
        hard_iron: FloatArray,
        soft_iron: FloatArray,
        R_dvl_rotation: FloatArray | None = None,
        head_rotated: bool = False,
        recording: Recording = STANDARD_RECORDING,
        seed: int = 0,
        heading_drift: HeadingDrift | None = None,
    ) -> None:
        s = config.sensors
        mag_spec, dvl_spec, depth_spec = required_sensors(config)
        self.config = config
        self.timing = timing
        self.seabed = seabed
        self.levels = levels
        self.delays = delays
        self.streams = streams
        self.dvl_message = dvl_message
        self.gravity = config.vehicle.gravity
        self.imu_errors = ImuErrors(s.imu, levels, streams)
        self.dvl_scale_error = dvl_scale_error(levels, streams)
        self.dvl_misalignment_rpy = dvl_misalignment(levels, streams)
        self.mag_hard_iron = mag_spec.hard_iron + (hard_iron if levels.mag_iron else 0.0)
        self.mag_soft_iron = (soft_iron if levels.mag_iron else np.eye(3)) @ mag_spec.soft_iron
        self._mag_truth: MagSpec = dataclasses.replace(
            mag_spec, hard_iron=self.mag_hard_iron, soft_iron=self.mag_soft_iron
        )
        self._dvl_spec: DvlSpec = dvl_spec
        rotation = np.eye(3) if R_dvl_rotation is None else R_dvl_rotation
        self._dvl_truth_mounting = Mounting(
            R_b_s=dvl_spec.mounting.R_b_s
            @ rotation
            @ misalignment_matrix(self.dvl_misalignment_rpy),
            t_b_s=dvl_spec.mounting.t_b_s,
        )
        # the transducers point where the configured mounting (misaligned) puts them: a
        # rotated DVL frame (a recording quirk) rotates the reported velocity, not the beams,
        # unless the head itself is rotated
        beam_rotation = rotation if head_rotated else np.eye(3)
        self._beam_mounting = Mounting(
            R_b_s=dvl_spec.mounting.R_b_s
            @ beam_rotation
            @ misalignment_matrix(self.dvl_misalignment_rpy),
            t_b_s=dvl_spec.mounting.t_b_s,
        )
        self._depth_spec = depth_spec
        self._mag_every = timing.imu_every * _rate_ratio(s.imu.rate_hz, mag_spec.rate_hz)
        self._heading_drift = heading_drift
        self.outages_s = outages_s
        outages_ns = tuple(
            (timing.epoch_ns + round(a * 1e9), timing.epoch_ns + round(b * 1e9))
            for a, b in outages_s
        )
        self.dvl_pings = DvlPingProcess(
            period_ns(dvl_spec.rate_hz, "sensors.dvl"), timing.epoch_ns, outages_ns, levels, streams
        )
        self._depth_period = period_ns(depth_spec.rate_hz, "sensors.depth")
        self._depth_next = timing.epoch_ns + timing.step_ns // 2 + self._depth_period // 4
        self._last_report_ns = timing.epoch_ns
        self._beams_dvl = dvl_spec.beam_unit_dvl()
        self.counts = {status.name.lower(): 0 for status in DvlStatus}
        self.recording = recording
        perfect = not levels.imu_noise
        self.ahrs: AhrsSynthesizer | None = None
        if recording.has_ahrs:
            self.ahrs = AhrsSynthesizer(
                recording.ahrs,
                seed=seed,
                rate_hz=s.imu.rate_hz,
                declination=field_declination_rad(mag_spec.field_n),
                perfect=perfect,
            )
        self.dead_reckoner: DeadReckoner | None = None
        if dvl_message is DvlMessage.DVL_MSGS:
            self.dead_reckoner = DeadReckoner()
            self._dvl_attitude = AhrsSynthesizer(
                DVL_AHRS_ERRORS,
                seed=seed + 7919,
                rate_hz=dvl_spec.rate_hz,
                declination=0.0,
                perfect=perfect,
            )

    @property
    def dvl_truth_mounting(self) -> Mounting:
        """The DVL's true mounting (configured, rotated as asked, misaligned)."""
        return self._dvl_truth_mounting

    def chunk(self, truth: Truth, k0: int, *, last: bool) -> SensorChunk:
        """Measurements in ``[truth.t_ns[0], truth.t_ns[-1])`` (end included when ``last``).

        ``k0`` is the grid step of the chunk's first row.
        """
        return SensorChunk(
            imu=self._imu(truth, k0, last=last),
            mag=self._mag(truth, k0, last=last),
            dvl=self._dvl(truth, last=last),
            depth=self._depth(truth, last=last),
            commands=self._commands(truth, k0, last=last),
        )

    def _rows(self, truth: Truth, k0: int, every: int, offset: int, *, last: bool) -> Int64Array:
        n_rows = len(truth) if last else len(truth) - 1
        k = k0 + np.arange(n_rows)
        return np.flatnonzero((k - offset) % every == 0)

    def _imu(self, truth: Truth, k0: int, *, last: bool) -> ImuChunk:
        timing = self.timing
        rows = self._rows(truth, k0, timing.imu_every, timing.imu_offset, last=last)
        at = truth.rows(rows)
        imu = self.config.sensors.imu
        R_nb = quaternions.to_rotation_matrices(at.q_nb_wxyz)
        f_true = sensors.accelerometer(
            R_nb, at.a_b, at.omega_b, at.omega_dot_b, imu.mounting, self.gravity
        )
        omega_true = sensors.gyroscope(at.omega_b, imu.mounting)
        gyro_bias, accel_bias, gyro_noise, accel_noise = self.imu_errors.next(len(at))
        delay = self.delays.draw(self.delays.imu, len(at), self.streams)
        q_nimu = quaternions.normalize(
            quaternions.multiply(at.q_nb_wxyz, R_to_quat_wxyz(imu.mounting.R_b_s)[None, :])
        )
        return ImuChunk(
            t_ns=at.t_ns,
            log_ns=at.t_ns + delay,
            f_imu=f_true + accel_bias + accel_noise,
            omega_imu=omega_true + gyro_bias + gyro_noise,
            gyro_bias=gyro_bias,
            accel_bias=accel_bias,
            q_nimu_wxyz=q_nimu,
            q_ahrs_wxyz=None if self.ahrs is None else self.ahrs.report(q_nimu),
        )

    def _mag(self, truth: Truth, k0: int, *, last: bool) -> MagChunk:
        """Magnetometer samples on IMU instants (every one at equal rates: one Xsens unit)."""
        rows = self._rows(truth, k0, self._mag_every, self.timing.imu_offset, last=last)
        at = truth.rows(rows)
        R_nb = quaternions.to_rotation_matrices(at.q_nb_wxyz)
        if self._heading_drift is not None:
            t_s = (at.t_ns - self.timing.epoch_ns).astype(np.float64) * 1e-9
            R_nb = self._heading_drift.apply(t_s, R_nb)
        m_true = sensors.magnetometer(R_nb, self._mag_truth)
        noise = self.streams["mag_noise"].standard_normal((len(at), 3))
        sigma = self._mag_truth.noise_sigma if self.levels.mag_noise else 0.0
        delay = self.delays.draw(self.delays.imu, len(at), self.streams)
        return MagChunk(t_ns=at.t_ns, log_ns=at.t_ns + delay, m_mag=m_true + noise * sigma)

    def _dvl(self, truth: Truth, *, last: bool) -> DvlChunk:
        pings = self.dvl_pings.pings(int(truth.t_ns[-1]), inclusive=last)
        for status in DvlStatus:
            self.counts[status.name.lower()] += int(np.count_nonzero(pings.status == status))
        keep = pings.status != DvlStatus.MISSING
        if self.dvl_message is DvlMessage.TWIST:
            keep &= pings.status != DvlStatus.INVALID
        t = pings.t_ns[keep]
        status = pings.status[keep]
        at = truth.at(t)
        n = len(at)
        spec = self._dvl_spec
        noise = self.streams["dvl_noise"].standard_normal((n, 3))
        outlier = self.streams["dvl_noise"].standard_normal((n, 3))
        invalid = self.streams["dvl_noise"].standard_normal((n, 3))
        v_true = sensors.dvl_velocity(
            at.v_b, at.omega_b, self._dvl_truth_mounting, self.dvl_scale_error
        )
        sigma = spec.noise_sigma if self.levels.dvl_noise else 0.0
        v = v_true + noise * sigma
        is_outlier = status == DvlStatus.OUTLIER
        v[is_outlier] += outlier[is_outlier] * self.levels.dvl_outlier_sigma
        is_invalid = status == DvlStatus.INVALID
        v[is_invalid] = v_true[is_invalid] + invalid[is_invalid] * _INVALID_VELOCITY_SIGMA

        R_nb = quaternions.to_rotation_matrices(at.q_nb_wxyz)
        mounting = self._beam_mounting
        p_dvl_n = at.p_n + R_nb @ mounting.t_b_s
        beams_n = np.einsum("nij,bj->nbi", R_nb @ mounting.R_b_s, self._beams_dvl)
        n_beams = self._beams_dvl.shape[0]
        range_noise = self.streams["dvl_noise"].standard_normal((n, n_beams))
        weak = self.streams["dvl_beams"].random((n, n_beams)) < BEAM_DROPOUT_PROBABILITY
        echoes = beam_echoes(
            self.seabed,
            p_dvl_n,
            beams_n,
            range_noise=range_noise * (spec.range_sigma if self.levels.dvl_noise else 0.0),
            weak=weak & self.levels.dvl_noise,
        )
        valid = ~is_invalid & echoes.locked
        altitude = np.where(valid, echoes.altitude, np.nan)
        ranges = np.where(valid[:, None], echoes.ranges, np.nan)
        beam_velocities = v @ self._beams_dvl.T
        fom = np.where(valid, max(sigma, 1e-4), 10.0 * _INVALID_VELOCITY_SIGMA)
        previous = np.concatenate([[self._last_report_ns], t[:-1]]) if n else t
        if n:
            self._last_report_ns = int(t[-1])
        delay = self.delays.draw(self.delays.dvl, n, self.streams)
        # the twist topic publishes valid reports only; the A50 message flags the others
        keep_valid = valid if self.dvl_message is DvlMessage.TWIST else np.ones(n, dtype=bool)
        dead_reckoning = None
        if self.dead_reckoner is not None:
            q_nd = quaternions.multiply(at.q_nb_wxyz, R_to_quat_wxyz(mounting.R_b_s)[None, :])
            dead_reckoning = self.dead_reckoner.step(t, v, valid, self._dvl_attitude.report(q_nd))
        return DvlChunk(
            t_ns=t[keep_valid],
            log_ns=(t + delay)[keep_valid],
            v_dvl=v[keep_valid],
            valid=valid[keep_valid],
            altitude=altitude[keep_valid],
            beam_ranges=ranges[keep_valid],
            beam_velocities=beam_velocities[keep_valid],
            fom=fom[keep_valid],
            since_last_ms=((t - previous) * 1e-6)[keep_valid],
            dead_reckoning=dead_reckoning,
        )

    def _depth(self, truth: Truth, *, last: bool) -> DepthChunk:
        end = int(truth.t_ns[-1])
        count = (end - self._depth_next) // self._depth_period + 1
        t = self._depth_next + np.arange(max(count, 0), dtype=np.int64) * self._depth_period
        t = t[(t < end) | (last & (t == end))]
        if t.size:
            self._depth_next = int(t[-1]) + self._depth_period
        at = truth.at(t)
        spec = self._depth_spec
        pressure_true = sensors.pressure_batch(
            at.p_n, quaternions.to_rotation_matrices(at.q_nb_wxyz), spec, self.gravity
        )
        noise = self.streams["depth_noise"].standard_normal(len(at))
        pressure = pressure_true + noise * (spec.noise_sigma if self.levels.depth_noise else 0.0)
        delay = self.delays.draw(self.delays.depth, len(at), self.streams)
        return DepthChunk(
            t_ns=t,
            log_ns=t + delay,
            pressure=pressure,
            depth=sensors.depth_from_pressure(
                pressure, spec.water_density, spec.atmospheric_pressure, self.gravity
            ),
        )

    def _commands(self, truth: Truth, k0: int, *, last: bool) -> CommandChunk:
        rows = self._rows(truth, k0, self.timing.command_every, 0, last=last)
        t = truth.t_ns[rows]
        delay = round(self.delays.thrusters * 1e9)
        return CommandChunk(t_ns=t, log_ns=t + delay, u=truth.inputs[rows])
