"""The ``[limits]`` table: parsing, the round trip through TOML, and the drops it decides."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest

from smoother.bag.adapters import Conversion
from smoother.bag.findings import Check, Decision, Findings
from smoother.bag.validation import drop_implausible
from smoother.config.limits import Limits, thruster_limit
from smoother.config.loader import config_from_dict, config_to_toml_dict
from smoother.errors import ConfigError
from smoother.streams import DepthSamples, ImuSamples, ThrusterInputs
from tests.vehicle_fixtures import falcon_config


def _with_limits(table: dict[str, Any]) -> dict[str, Any]:
    document = config_to_toml_dict(falcon_config())
    document["limits"] = table
    return document


def test_limits_parse_with_units_and_round_trip():
    table = {"angular_rate": {"value": 500.0, "unit": "deg/s"}, "depth_m": [-1.0, 300.0]}
    config = config_from_dict(_with_limits(table), source="t.toml")
    assert config.limits.angular_rate == pytest.approx(math.radians(500.0))
    assert config.limits.depth_m == (-1.0, 300.0)
    assert config.limits.dvl_speed == Limits().dvl_speed
    again = config_from_dict(config_to_toml_dict(config), source="again.toml")
    assert again.limits == config.limits
    assert "limits" not in config_to_toml_dict(falcon_config())  # defaults are not written


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"depth_m": [10.0, 5.0]}, "min < max"),
        ({"thruster_input": 0.0}, "must be positive"),
        ({"magnetic_field": {"value": 1.0, "unit": "m/s"}}, "not a magnetic field unit"),
    ],
)
def test_bad_limits_are_one_line_errors(table, message):
    with pytest.raises(ConfigError, match=message):
        config_from_dict(_with_limits(table), source="t.toml")


def test_values_beyond_the_limits_are_dropped_and_reported():
    n = 5
    t = np.arange(n, dtype=np.int64) * 10_000_000
    omega = np.zeros((n, 3))
    omega[2, 1] = 1e300
    f = np.tile([0.0, 0.0, -9.81], (n, 1))
    f[3, 0] = -400.0
    findings = Findings()
    kept = drop_implausible(ImuSamples(t, f, omega), findings, Conversion(), topic="/imu")
    assert kept.t_ns.tolist() == [0, 10_000_000, 40_000_000]
    assert [(x.check, x.decision, x.count) for x in findings.items] == [
        (Check.IMPLAUSIBLE, Decision.DROP, 1),
        (Check.IMPLAUSIBLE, Decision.DROP, 1),
    ]
    depth = DepthSamples(t, np.array([1.0, -6.0, 20000.0, 3.0, 4.0]))
    assert len(drop_implausible(depth, Findings(), Conversion(), topic="/d")) == 3


def test_thruster_limit_follows_the_vehicle_unless_configured():
    conversion = Conversion(thruster_input_range=(-100.0, 100.0))
    assert thruster_limit(conversion.limits, conversion.thruster_input_range) == 1000.0
    limited = dataclasses.replace(conversion, limits=Limits(thruster_input=50.0))
    u = ThrusterInputs(np.arange(2, dtype=np.int64), np.array([[10.0, 60.0], [10.0, 20.0]]))
    assert len(drop_implausible(u, Findings(), limited, topic="/u")) == 1
