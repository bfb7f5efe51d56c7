"""The magnetometer calibration: hard iron up to half the field and soft iron up to 20 %
recovered from full coverage (norm spread after at most 1 %), the fallbacks of partial and
one-axis recordings with their one-line messages, the misalignment to the IMU from the
gyro, and a recording too poor to fit."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from smoother.config.model import MagSpec
from smoother.errors import EstimationError
from smoother.identify.mag_alignment import fit_misalignment
from smoother.identify.magnetometer import IronModel, calibrate_iron
from smoother.rotations import rpy_to_R
from smoother.sensors import magnetometer
from smoother.simulate.mag_dance import Iron, dance_attitudes
from smoother.simulate.mission import default_config
from smoother.streams import ImuSamples


def _mag_spec() -> MagSpec:
    spec = default_config().sensors.mag
    assert spec is not None
    return spec


SPEC = _mag_spec()
FIELD = float(np.linalg.norm(SPEC.field_n))


def _samples(R_nb: np.ndarray, iron: Iron, seed: int = 0) -> np.ndarray:
    truth = MagSpec(
        rate_hz=SPEC.rate_hz,
        mounting=SPEC.mounting,
        noise_sigma=SPEC.noise_sigma,
        field_n=SPEC.field_n,
        hard_iron=iron.hard_iron,
        soft_iron=iron.soft_iron,
    )
    noise = np.random.default_rng(seed).normal(0.0, SPEC.noise_sigma, (R_nb.shape[0], 3))
    result: np.ndarray = magnetometer(R_nb, truth) + noise
    return result


def _times(seconds: float) -> np.ndarray:
    return np.arange(round(seconds * 20.0)) / 20.0


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_full_coverage_recovers_half_a_field_of_hard_iron(seed: int) -> None:
    iron = Iron.drawn(seed, 0.5, 0.2, FIELD)
    m = _samples(dance_attitudes("mag-dance", _times(180.0)), iron, seed)
    calibration = calibrate_iron(m, SPEC)
    assert calibration.model is IronModel.FULL
    assert calibration.spread_before > 0.05
    assert calibration.spread_after < 0.01
    assert calibration.coverage > 0.5
    np.testing.assert_allclose(calibration.hard_iron, iron.hard_iron, atol=0.002 * FIELD)
    np.testing.assert_allclose(calibration.soft_iron, iron.soft_iron, atol=0.003)
    assert calibration.message().startswith("magnetometer: hard and soft iron fitted")


def test_yaw_only_falls_back_to_the_horizontal_components() -> None:
    iron = Iron.drawn(4, 0.5, 0.2, FIELD)
    m = _samples(dance_attitudes("mag-dance-yaw", _times(120.0)), iron)
    calibration = calibrate_iron(m, SPEC)
    assert calibration.model is IronModel.HORIZONTAL
    assert "turns about one axis only" in calibration.message()
    assert "vertical components stay as configured" in calibration.message()
    assert calibration.spread_after < 0.01 < calibration.spread_before
    np.testing.assert_allclose(calibration.soft_iron[:2, :2], iron.soft_iron[:2, :2], atol=0.003)
    assert calibration.hard_iron[2] == SPEC.hard_iron[2]  # as configured
    # level headings come out right
    t = _times(120.0)
    corrected = (m - calibration.hard_iron) @ np.linalg.inv(calibration.soft_iron).T
    heading = np.arctan2(-corrected[:, 1], corrected[:, 0])
    declination = math.atan2(SPEC.field_n[1], SPEC.field_n[0])
    truth = 2.0 * math.pi * t / 60.0 - declination
    error = np.angle(np.exp(1j * (heading - truth)))
    assert np.max(np.abs(np.degrees(error))) < 1.0


def test_tilts_short_of_the_sphere_fit_the_hard_iron_only() -> None:
    t = _times(180.0)
    yaw = 2.0 * math.pi * t / 40.0
    tilt = math.radians(35.0) * np.sin(2.0 * math.pi * t / 23.0)
    R_nb = np.array(
        [rpy_to_R(float(a), 0.5 * float(a), float(y)) for a, y in zip(tilt, yaw, strict=True)]
    )
    iron = Iron(hard_iron=np.array([10e-6, -5e-6, 8e-6]), soft_iron=np.eye(3))
    calibration = calibrate_iron(_samples(R_nb, iron), SPEC)
    assert calibration.model is IronModel.HARD
    assert "hard iron only" in calibration.message()
    np.testing.assert_allclose(calibration.hard_iron, iron.hard_iron, atol=0.002 * FIELD)
    np.testing.assert_array_equal(calibration.soft_iron, SPEC.soft_iron)


def test_a_quarter_turn_is_too_little() -> None:
    t = _times(30.0)
    R_nb = np.array([rpy_to_R(0.0, 0.0, 0.5 * math.pi * s / 30.0) for s in t])
    with pytest.raises(EstimationError, match="does not turn the magnetometer enough"):
        calibrate_iron(_samples(R_nb, Iron.drawn(5, 0.3, 0.1, FIELD)), SPEC)


def test_the_misalignment_comes_from_the_gyro() -> None:
    t = _times(180.0)
    R_nb = dance_attitudes("mag-dance", t)
    rotation = rpy_to_R(*np.radians([1.0, -2.0, 3.0]))  # the soft iron's rotation part
    symmetric = Iron.drawn(6, 0.3, 0.1, FIELD)
    m = _samples(R_nb, Iron(symmetric.hard_iron, symmetric.soft_iron @ rotation))
    calibration = calibrate_iron(m, SPEC)
    assert calibration.spread_after < 0.01
    corrected = (m - calibration.hard_iron) @ np.linalg.inv(calibration.soft_iron).T
    steps = [_log(a.T @ b) * 20.0 for a, b in itertools.pairwise(R_nb)]
    omega = np.array([*steps, steps[-1]])  # sample k holds over [t_k, t_k+1)
    t_ns = np.round(t * 1e9).astype(np.int64)
    imu = ImuSamples(t_ns=t_ns, f_imu=np.zeros((t.shape[0], 3)), omega_imu=omega)
    misalignment = fit_misalignment(t_ns, corrected, imu, R_b_imu=np.eye(3), R_b_mag=np.eye(3))
    assert misalignment is not None and misalignment.determined
    # the calibrated frame is the sensor's turned by the soft iron's rotation part
    np.testing.assert_allclose(misalignment.phi, _log(rotation), atol=math.radians(0.05))
    assert np.all(misalignment.sigma < math.radians(0.05))


def _log(R: np.ndarray) -> np.ndarray:
    from smoother.rotations import so3_log

    result: np.ndarray = so3_log(R)
    return result
