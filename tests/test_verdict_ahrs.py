"""The verdict with an AHRS instead of a magnetometer: a clean recording is ok, the gyro is
checked against the AHRS's own rotation (a gyro in deg/s fails naming the unit)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from smoother.config.model import Config
from smoother.estimate import EstimatorOptions
from smoother.evaluation.verdict import Status, judge
from smoother.pipeline.registry import run_estimator
from smoother.simulate import run_scenario
from smoother.simulate.recording_options import HeadingTopics, Recording
from smoother.streams import SensorData


@pytest.fixture(scope="module")
def lake_ahrs() -> tuple[SensorData, Config]:
    sim = run_scenario("lake-transect", seed=3, recording=Recording(heading=HeadingTopics.AHRS))
    return sim.sensor_data, sim.config


def _verdict(data: SensorData, config: Config, estimator: str, options: EstimatorOptions):
    return judge(run_estimator(data, config, estimator, options), data, config, options)


def test_a_clean_ahrs_recording_is_ok(lake_ahrs) -> None:
    data, config = lake_ahrs
    assert data.mag is None
    verdict = _verdict(data, config, "isam2", EstimatorOptions())
    assert verdict.status is Status.OK, [r.line() for r in verdict.reasons]
    assert verdict.checks["gyro_ahrs_scale"] == pytest.approx(1.0, abs=0.05)
    assert verdict.checks["ahrs_nis"] is not None


def test_a_gyro_in_degrees_fails_against_the_ahrs(lake_ahrs) -> None:
    data, config = lake_ahrs
    in_degrees = dataclasses.replace(data.imu, omega_imu=np.degrees(data.imu.omega_imu))
    options = EstimatorOptions(extended=True)
    verdict = _verdict(dataclasses.replace(data, imu=in_degrees), config, "ekf-kinematic", options)
    assert verdict.status is Status.FAILED
    gyro = [r for r in verdict.reasons if r.check == "gyro_ahrs_scale"]
    assert gyro and 'gyro_unit = "deg/s"' in gyro[0].cause
    assert verdict.checks["gyro_ahrs_scale"] == pytest.approx(1 / 57.3, rel=0.15)
