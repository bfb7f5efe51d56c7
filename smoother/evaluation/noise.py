"""Noise levels that fit the recording: measured from the data and from a run's residuals.

A configured noise is often a datasheet figure, while the vehicle's real one is larger
(vibration, waves, a sensor near iron). Two measurements, both without ground truth:

- The IMU's per-sample noise from its own samples: the second difference
  ``d2_k = x_{k+1} - 2 x_k + x_{k-1}`` of white noise of sigma ``s`` has the variance
  ``6 s^2``, while the motion of a vehicle (smooth at the IMU rate) adds little; the
  robust sigma ``1.4826 MAD(d2) / sqrt(6)`` per axis, averaged over the axes, against the
  configured ``density * sqrt(rate)`` gives :func:`measured_imu_noise`'s ratios. Real
  motion within three samples counts as noise here, which is what a smoother that
  cannot model it needs.
- The aiding sensors' noise from a run's residuals (variance components): the mean NIS
  of a sensor's fused measurements over its expectation estimates the square of the
  factor its sigma is off by (:func:`residual_noise_scales`).

:func:`noise_scales` combines them into one :class:`NoiseScales` (each at least 1: a
noise is only ever raised); :func:`scaled_inputs` applies them to a configuration and
the DVL reports' covariances.
The pipeline's ``adapt_noise`` iterates: run, measure, scale, run again.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import Config
from smoother.estimate import Estimate, InnovationStatus
from smoother.streams import ImuSamples, SensorData

FloatArray = NDArray[np.float64]

#: Below this many IMU samples the noise is not measured.
_MIN_SAMPLES = 100
_MAD_TO_SIGMA = 1.4826


@dataclass(frozen=True)
class NoiseScales:
    """Factors (>= 1) on the configured noise sigmas and densities, per sensor."""

    gyro: float = 1.0
    accel: float = 1.0
    dvl: float = 1.0
    mag: float = 1.0
    depth: float = 1.0

    def to_json(self) -> dict[str, float]:
        """The scales as summary.json records them."""
        return dataclasses.asdict(self)

    def largest_change(self, other: NoiseScales) -> float:
        """The largest ratio between a scale here and in ``other`` (>= 1)."""
        pairs = zip(dataclasses.astuple(self), dataclasses.astuple(other), strict=True)
        return float(max(max(a / b, b / a) for a, b in pairs))

    def times(self, other: NoiseScales) -> NoiseScales:
        """The scales of applying ``self`` after ``other``."""
        pairs = zip(dataclasses.astuple(self), dataclasses.astuple(other), strict=True)
        return NoiseScales(*(a * b for a, b in pairs))


def _sample_sigma(values: FloatArray) -> float:
    """Robust per-sample white-noise sigma of (N, 3) samples from their second differences."""
    second = values[2:] - 2.0 * values[1:-1] + values[:-2]
    mad = np.median(np.abs(second - np.median(second, axis=0)), axis=0)
    return float(np.mean(_MAD_TO_SIGMA * mad / math.sqrt(6.0)))


def measured_imu_noise(imu: ImuSamples, config: Config) -> tuple[float, float] | None:
    """The gyro's and the accelerometer's measured per-sample sigma over the configured one
    (None with fewer than 100 samples)."""
    if len(imu) < _MIN_SAMPLES:
        return None
    spec = config.sensors.imu
    rate_hz = 1e9 / float(np.median(np.diff(imu.t_ns)))
    gyro = _sample_sigma(imu.omega_imu) / (spec.gyro_noise_density * math.sqrt(rate_hz))
    accel = _sample_sigma(imu.f_imu) / (spec.accel_noise_density * math.sqrt(rate_hz))
    return gyro, accel


def residual_noise_scales(estimate: Estimate) -> dict[str, float]:
    """``sqrt(mean NIS / dof)`` of each aiding sensor's fused measurements (DVL, mag, depth)."""
    scales: dict[str, float] = {}
    for sensor in ("dvl", "mag", "depth"):
        log = estimate.innovations.get(sensor)
        if log is None:
            continue
        nis = log.nis[(log.status == InnovationStatus.FUSED) & np.isfinite(log.nis)]
        if nis.shape[0]:
            scales[sensor] = math.sqrt(float(np.mean(nis)) / log.nis_dof)
    return scales


def noise_scales(estimate: Estimate, imu: ImuSamples, config: Config) -> NoiseScales:
    """The scales that make the configured noise fit this run (each at least 1)."""
    measured = measured_imu_noise(imu, config) or (1.0, 1.0)
    residual = residual_noise_scales(estimate)
    return NoiseScales(
        gyro=max(1.0, measured[0]),
        accel=max(1.0, measured[1]),
        dvl=max(1.0, residual.get("dvl", 1.0)),
        mag=max(1.0, residual.get("mag", 1.0)),
        depth=max(1.0, residual.get("depth", 1.0)),
    )


def scaled_inputs(
    data: SensorData, config: Config, scales: NoiseScales
) -> tuple[SensorData, Config]:
    """``data`` and ``config`` with the white-noise densities and sigmas multiplied by
    ``scales``: the configuration's, and the DVL reports' own covariances (which the
    estimators prefer to the configured sigma), by ``scales.dvl ** 2``."""
    if data.dvl is not None:
        dvl = dataclasses.replace(data.dvl, cov_dvl=data.dvl.cov_dvl * scales.dvl**2)
        data = dataclasses.replace(data, dvl=dvl)
    return data, _scaled_config(config, scales)


def _scaled_config(config: Config, scales: NoiseScales) -> Config:
    sensors = config.sensors
    imu = dataclasses.replace(
        sensors.imu,
        gyro_noise_density=sensors.imu.gyro_noise_density * scales.gyro,
        accel_noise_density=sensors.imu.accel_noise_density * scales.accel,
    )
    mag = sensors.mag
    if mag is not None:
        mag = dataclasses.replace(mag, noise_sigma=mag.noise_sigma * scales.mag)
    dvl = sensors.dvl
    if dvl is not None:
        dvl = dataclasses.replace(dvl, noise_sigma=dvl.noise_sigma * scales.dvl)
    depth = sensors.depth
    if depth is not None:
        depth = dataclasses.replace(depth, noise_sigma=depth.noise_sigma * scales.depth)
    sensors = dataclasses.replace(sensors, imu=imu, mag=mag, dvl=dvl, depth=depth)
    return dataclasses.replace(config, sensors=sensors)
