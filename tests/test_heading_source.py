"""The choice of the heading source: magnetometer, AHRS, both (heading bias), none."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from smoother.config.ahrs import default_ahrs
from smoother.config.model import HeadingSource
from smoother.heading_source import choose_heading
from smoother.streams import AttitudeSamples, ImuSamples, MagSamples, SensorData
from tests.vehicle_fixtures import falcon_config

T = np.arange(5, dtype=np.int64)
IMU = ImuSamples(t_ns=T, f_imu=np.zeros((5, 3)), omega_imu=np.zeros((5, 3)))
MAG = MagSamples(t_ns=T, m_mag=np.ones((5, 3)))
AHRS = AttitudeSamples(t_ns=T, q_ns_wxyz=np.tile([1.0, 0, 0, 0], (5, 1)), sigma_rad=np.ones((5, 3)))


def _config(source: HeadingSource, *, bias: bool = False):
    config = falcon_config()
    ahrs = dataclasses.replace(default_ahrs(config.sensors.imu), heading_bias=bias)
    return dataclasses.replace(
        config, sensors=dataclasses.replace(config.sensors, ahrs=ahrs, heading_source=source)
    )


@pytest.mark.parametrize(
    ("source", "mag", "ahrs", "use_mag", "bias", "expected"),
    [
        (HeadingSource.AUTO, True, True, True, False, "magnetometer"),
        (HeadingSource.AUTO, True, True, False, False, "ahrs"),
        (HeadingSource.AUTO, False, True, True, False, "ahrs"),
        (HeadingSource.AUTO, True, True, True, True, "magnetometer+ahrs"),
        (HeadingSource.AUTO, False, False, True, False, "none"),
        (HeadingSource.AHRS, True, True, True, False, "ahrs"),
        (HeadingSource.AHRS, True, False, True, False, "none"),
        (HeadingSource.MAGNETOMETER, True, True, True, True, "magnetometer"),
        (HeadingSource.NONE, True, True, True, False, "none"),
    ],
)
def test_the_heading_source(source, mag, ahrs, use_mag, bias, expected) -> None:  # noqa: PLR0917
    data = SensorData(imu=IMU, mag=MAG if mag else None, ahrs=AHRS if ahrs else None)
    choice = choose_heading(data, _config(source, bias=bias), use_mag=use_mag)
    assert choice.source == expected
    assert (choice.mag is not None) == ("magnetometer" in expected)
    assert (choice.ahrs is not None) == ("ahrs" in expected)
    assert choice.notes
