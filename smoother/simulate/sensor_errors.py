"""Sensor error models: noise, biases, scale and mounting errors, DVL report faults, delays.

Every random quantity comes from its own generator spawned from the run's seed
(:class:`ErrorStreams`), so the same seed gives the same errors whatever else
changes, and chunked generation equals generation at once.

Magnitudes (:class:`ErrorLevels`, ``REALISTIC``):
- IMU: white noise with per-sample sigma ``density * sqrt(rate)``; turn-on
  biases ``N(0, sigma_b^2)`` per axis; bias random walk
  ``b_{j+1} = b_j + sigma_rw sqrt(dt) N(0, 1)`` (densities from the config).
- Magnetometer: white noise (config sigma); the scenario's uncalibrated
  hard/soft iron on top of the configured calibration; the scenario's slowly varying
  heading error (:class:`HeadingDrift`, none in most scenarios).
- DVL: scale error of 0.2-0.4 % (random sign), mounting misalignment
  ``N(0, (0.1 deg)^2)`` per axis, white noise (config sigma); reports every
  nominal period with +-10 % jitter; outliers (3 per mille, ``N(0, 0.3^2)``
  m/s per axis, still reported valid); invalid reports (5 %, bottom lock
  lost: the A50 message flags them, the twist topic omits them); random
  dropouts (a gap starts with probability 0.5 % per report and lasts a
  geometric number of reports, mean 8) and the scenario's outage segments
  (no messages at all).
- Depth: white pressure noise (config sigma, Pa).
- Transport delays (log time minus header stamp): IMU and magnetometer
  2-3 ms, DVL 30-60 ms, pressure 5-6 ms, thruster commands a constant 10 ms.

``PERFECT`` switches all of it off (noise, biases, scale and mounting
errors, outliers, invalid reports, dropouts, delays); the DVL keeps its
jittered report instants.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import ImuSpec
from smoother.rotations import rpy_to_R

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]


@dataclass(frozen=True)
class ErrorLevels:
    """Switches and magnitudes of the error models (see the module docstring)."""

    imu_noise: bool
    imu_bias: bool
    mag_noise: bool
    mag_iron: bool
    depth_noise: bool
    dvl_noise: bool
    dvl_scale_error: tuple[float, float]
    dvl_misalignment_sigma_deg: float
    dvl_outlier_probability: float
    dvl_outlier_sigma: float
    dvl_invalid_probability: float
    dvl_dropout_probability: float
    dvl_dropout_mean_reports: float
    dvl_jitter: float
    delays: bool


REALISTIC = ErrorLevels(
    imu_noise=True,
    imu_bias=True,
    mag_noise=True,
    mag_iron=True,
    depth_noise=True,
    dvl_noise=True,
    dvl_scale_error=(0.002, 0.004),
    dvl_misalignment_sigma_deg=0.1,
    dvl_outlier_probability=0.003,
    dvl_outlier_sigma=0.3,
    dvl_invalid_probability=0.05,
    dvl_dropout_probability=0.005,
    dvl_dropout_mean_reports=8.0,
    dvl_jitter=0.1,
    delays=True,
)

PERFECT = ErrorLevels(
    imu_noise=False,
    imu_bias=False,
    mag_noise=False,
    mag_iron=False,
    depth_noise=False,
    dvl_noise=False,
    dvl_scale_error=(0.0, 0.0),
    dvl_misalignment_sigma_deg=0.0,
    dvl_outlier_probability=0.0,
    dvl_outlier_sigma=0.0,
    dvl_invalid_probability=0.0,
    dvl_dropout_probability=0.0,
    dvl_dropout_mean_reports=1.0,
    dvl_jitter=0.1,
    delays=False,
)


@dataclass(frozen=True)
class HeadingDrift:
    """A slowly varying magnetometer heading error (an uncompensated, slowly changing
    disturbance such as a battery's field or a temperature drift of the soft iron): the
    sensor measures the field of a vehicle turned by ``psi(t) = amplitude sin(2 pi t /
    period)`` about the down axis (``t`` from the mission start), so the heading from it
    is off by ``psi``. ``amplitude_deg`` degrees, ``period_s`` seconds; zero: none."""

    amplitude_deg: float = 0.0
    period_s: float = 14400.0

    def angle_rad(self, t_s: FloatArray) -> FloatArray:
        """``psi(t)`` (rad) at ``t_s`` seconds from the start."""
        result: FloatArray = np.radians(self.amplitude_deg) * np.sin(
            2.0 * np.pi * t_s / self.period_s
        )
        return result

    def apply(self, t_s: FloatArray, R_nb: FloatArray) -> FloatArray:
        """The rotations ``Rz(psi(t)) R_nb`` (N, 3, 3) the magnetometer sees."""
        psi = self.angle_rad(t_s)
        c, s = np.cos(psi), np.sin(psi)
        Rz = np.zeros((psi.size, 3, 3))
        Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = c, -s, s, c, 1.0
        result: FloatArray = Rz @ R_nb
        return result


class ErrorStreams:
    """Independent random generators per error source, spawned from one seed."""

    NAMES = (
        "realised",
        "imu_noise",
        "imu_bias_walk",
        "mag_noise",
        "dvl_timing",
        "dvl_faults",
        "dvl_noise",
        "depth_noise",
        "delays",
        "dvl_beams",  # appended last: the other streams stay as they were
    )

    def __init__(self, seed: int) -> None:
        children = np.random.SeedSequence(seed).spawn(len(self.NAMES))
        self._generators = {
            name: np.random.Generator(np.random.PCG64(child))
            for name, child in zip(self.NAMES, children, strict=True)
        }

    def __getitem__(self, name: str) -> np.random.Generator:
        return self._generators[name]


class ImuErrors:
    """Turn-on biases, bias random walk and white noise of the gyro and accelerometer.

    Biases are in the IMU frame (rad/s, m/s^2). :meth:`next` continues the
    random walk across calls.
    """

    def __init__(self, spec: ImuSpec, levels: ErrorLevels, streams: ErrorStreams) -> None:
        self._spec = spec
        self._levels = levels
        self._noise = streams["imu_noise"]
        self._walk = streams["imu_bias_walk"]
        realised = streams["realised"]
        self.gyro_bias0: FloatArray = realised.normal(0.0, spec.gyro_bias_sigma, 3)
        self.accel_bias0: FloatArray = realised.normal(0.0, spec.accel_bias_sigma, 3)
        if not levels.imu_bias:
            self.gyro_bias0 = np.zeros(3)
            self.accel_bias0 = np.zeros(3)
        self._gyro_bias = self.gyro_bias0.copy()
        self._accel_bias = self.accel_bias0.copy()
        self._started = False

    def next(self, count: int) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(gyro bias, accel bias, gyro noise, accel noise), each (count, 3), for the next samples.

        The first sample of the run carries the turn-on bias; every further
        sample adds one random-walk increment.
        """
        spec = self._spec
        step = np.sqrt(1.0 / spec.rate_hz)
        walk = self._walk.standard_normal((count, 6))
        gyro_noise = self._noise.standard_normal((count, 3)) * spec.gyro_sigma
        accel_noise = self._noise.standard_normal((count, 3)) * spec.accel_sigma
        if not self._started:
            walk[0] = 0.0
            self._started = True
        if self._levels.imu_bias:
            gyro = self._gyro_bias + np.cumsum(walk[:, :3] * spec.gyro_bias_random_walk * step, 0)
            accel = self._accel_bias + np.cumsum(
                walk[:, 3:] * spec.accel_bias_random_walk * step, 0
            )
        else:
            gyro = np.zeros((count, 3))
            accel = np.zeros((count, 3))
        if count:
            self._gyro_bias, self._accel_bias = gyro[-1].copy(), accel[-1].copy()
        if not self._levels.imu_noise:
            gyro_noise = np.zeros((count, 3))
            accel_noise = np.zeros((count, 3))
        return gyro, accel, gyro_noise, accel_noise

    @property
    def gyro_bias(self) -> FloatArray:
        """The gyro bias after the last sample drawn, rad/s."""
        return self._gyro_bias.copy()

    @property
    def accel_bias(self) -> FloatArray:
        """The accelerometer bias after the last sample drawn, m/s^2."""
        return self._accel_bias.copy()


class DvlStatus(IntEnum):
    """What happened to one DVL ping."""

    VALID = 0  # a good bottom-track report
    OUTLIER = 1  # reported valid, but with a gross error
    INVALID = 2  # bottom lock lost: the driver flags the report
    MISSING = 3  # no report at all (dropout or outage segment)


@dataclass(frozen=True)
class DvlPings:
    """DVL ping instants (ns) and their status."""

    t_ns: Int64Array
    status: NDArray[np.int8]


class DvlPingProcess:
    """Ping instants with jitter and the fault status of each ping, chunk by chunk.

    ``outages_ns`` are (start, end) stamp segments with no reports.
    """

    def __init__(
        self,
        period_ns: int,
        first_ns: int,
        outages_ns: tuple[tuple[int, int], ...],
        levels: ErrorLevels,
        streams: ErrorStreams,
    ) -> None:
        self._period = period_ns
        self._levels = levels
        self._timing = streams["dvl_timing"]
        self._faults = streams["dvl_faults"]
        self._next_ns = first_ns + int(self._timing.uniform(0.0, period_ns))
        self._outages = outages_ns
        self._gap_left = 0
        self.random_gaps_ns: list[tuple[int, int]] = []
        self._gap_start: int | None = None

    def pings(self, end_ns: int, *, inclusive: bool) -> DvlPings:
        """Pings up to ``end_ns`` (included when ``inclusive``), continuing from the last call."""
        stamps: list[int] = []
        while self._next_ns < end_ns or (inclusive and self._next_ns == end_ns):
            stamps.append(self._next_ns)
            jitter = self._timing.uniform(-self._levels.dvl_jitter, self._levels.dvl_jitter)
            self._next_ns += round(self._period * (1.0 + jitter))
        t = np.asarray(stamps, dtype=np.int64)
        status = np.full(t.shape[0], DvlStatus.VALID, dtype=np.int8)
        levels = self._levels
        draws = self._faults.random((t.shape[0], 3))
        for j in range(t.shape[0]):
            if self._gap_left == 0 and draws[j, 0] < levels.dvl_dropout_probability:
                p = 1.0 / levels.dvl_dropout_mean_reports
                self._gap_left = int(self._faults.geometric(p))
                self._gap_start = int(t[j])
            if self._gap_left > 0:
                status[j] = DvlStatus.MISSING
                self._gap_left -= 1
                if self._gap_left == 0 and self._gap_start is not None:
                    self.random_gaps_ns.append((self._gap_start, int(t[j])))
                    self._gap_start = None
            elif draws[j, 1] < levels.dvl_invalid_probability:
                status[j] = DvlStatus.INVALID
            elif draws[j, 2] < levels.dvl_outlier_probability:
                status[j] = DvlStatus.OUTLIER
        for start, end in self._outages:
            status[(t >= start) & (t < end)] = DvlStatus.MISSING
        return DvlPings(t_ns=t, status=status)

    def close(self) -> None:
        """End an open random gap at the last ping seen (for the record)."""
        if self._gap_start is not None:
            self.random_gaps_ns.append((self._gap_start, self._next_ns))
            self._gap_start = None


def dvl_scale_error(levels: ErrorLevels, streams: ErrorStreams) -> float:
    """Realised DVL scale error (dimensionless): magnitude uniform in the range, random sign."""
    low, high = levels.dvl_scale_error
    generator = streams["realised"]
    magnitude = generator.uniform(low, high)
    sign = 1.0 if generator.random() < 0.5 else -1.0
    return float(sign * magnitude)


def dvl_misalignment(levels: ErrorLevels, streams: ErrorStreams) -> FloatArray:
    """Realised DVL mounting misalignment as roll, pitch, yaw (rad)."""
    sigma = np.deg2rad(levels.dvl_misalignment_sigma_deg)
    result: FloatArray = streams["realised"].normal(0.0, 1.0, 3) * sigma
    return result


def misalignment_matrix(rpy: FloatArray) -> FloatArray:
    """Rotation of the true DVL frame relative to the configured one."""
    return rpy_to_R(float(rpy[0]), float(rpy[1]), float(rpy[2]))


@dataclass(frozen=True)
class TransportDelays:
    """Log time minus header stamp per topic: ``base + U(0, spread)`` seconds."""

    imu: tuple[float, float]
    dvl: tuple[float, float]
    depth: tuple[float, float]
    thrusters: float

    def draw(self, which: tuple[float, float], count: int, streams: ErrorStreams) -> Int64Array:
        """Delays (ns) for ``count`` messages of a topic with (base, spread) ``which``."""
        base, spread = which
        values = base + streams["delays"].uniform(0.0, 1.0, count) * spread
        return np.round(values * 1e9).astype(np.int64)


REALISTIC_DELAYS = TransportDelays(
    imu=(0.002, 0.001), dvl=(0.030, 0.030), depth=(0.005, 0.001), thrusters=0.010
)
NO_DELAYS = TransportDelays(imu=(0.0, 0.0), dvl=(0.0, 0.0), depth=(0.0, 0.0), thrusters=0.0)
