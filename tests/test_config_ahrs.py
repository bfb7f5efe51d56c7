"""``[sensors.ahrs]``, ``[sensors] heading_source``, ``[origin] magnetic_declination_deg`` and the
new ``[topics]`` keys: parsing, round trip and one-line errors."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from smoother.config import config_to_toml_dict
from smoother.config.loader import config_from_dict
from smoother.config.model import AhrsFactor, HeadingSource
from smoother.config.topics import parse_topics, topics_to_toml
from smoother.errors import ConfigError
from tests.test_config import falcon_document, parse

AHRS = {
    "rate_hz": 50.0,
    "mounting": {"rpy_deg": [0.0, 0.0, 90.0]},
    "heading_noise": {"sigma": 0.8, "unit": "deg"},
    "factor": "attitude",
    "heading_bias": True,
    "heading_bias_sigma": {"sigma": 5.0, "unit": "deg"},
}


def _document(**changes: Any) -> dict[str, Any]:
    document = falcon_document()
    document["sensors"]["ahrs"] = dict(AHRS)
    document["sensors"]["heading_source"] = "ahrs"
    document["origin"] = {
        "latitude_deg": 58.0,
        "longitude_deg": 14.0,
        "magnetic_declination_deg": 4.0,
    }
    for key, value in changes.items():
        document["sensors"]["ahrs"][key] = value
    return document


def test_the_ahrs_is_read_and_written_back() -> None:
    config = parse(_document())
    ahrs = config.sensors.ahrs
    assert ahrs is not None and ahrs.rate_hz == 50.0 and ahrs.factor is AhrsFactor.ATTITUDE
    assert ahrs.heading_sigma == pytest.approx(math.radians(0.8))
    assert ahrs.roll_pitch_sigma == pytest.approx(math.radians(0.5))  # the default
    assert ahrs.heading_bias and ahrs.heading_bias_sigma == pytest.approx(math.radians(5.0))
    assert config.sensors.heading_source is HeadingSource.AHRS
    assert config.origin is not None and config.origin.magnetic_declination_deg == 4.0
    again = config_from_dict(config_to_toml_dict(config), source="again.toml")
    back = again.sensors.ahrs
    assert back is not None
    assert (back.rate_hz, back.factor, back.heading_bias) == (ahrs.rate_hz, ahrs.factor, True)
    assert back.heading_sigma == pytest.approx(ahrs.heading_sigma)
    assert back.heading_bias_sigma == pytest.approx(ahrs.heading_bias_sigma)
    np.testing.assert_allclose(back.mounting.R_b_s, ahrs.mounting.R_b_s, atol=1e-12)
    assert again.sensors.heading_source is HeadingSource.AHRS
    assert again.origin == config.origin


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"factor": "yaw"}, r"sensors\.ahrs\.factor: must be one of"),
        (
            {"heading_noise": {"sigma": 1.0, "unit": "m"}},
            r"heading_noise\.unit: 'm' is not a angle",
        ),
        ({"heading_noise": {"sigma": 0.0, "unit": "deg"}}, "must be a positive sigma"),
        ({"headingbias": True}, 'did you mean "heading_bias"'),
    ],
)
def test_bad_ahrs_keys_are_one_line(change: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse(_document(**change))


def test_a_bad_heading_source_and_declination() -> None:
    document = _document()
    document["sensors"]["heading_source"] = "compass"
    with pytest.raises(ConfigError, match=r"sensors\.heading_source: must be one of"):
        parse(document)
    document = _document()
    document["origin"]["magnetic_declination_deg"] = 200.0
    with pytest.raises(ConfigError, match=r"magnetic_declination_deg: must be in \[-180, 180\]"):
        parse(document)


TOPICS = {
    "imu": {"topic": "/imu", "north": "magnetic"},
    "ahrs": {
        "topic": "/heading",
        "type": "std_msgs/msg/Float32",
        "unit": "deg",
        "direction": "counterclockwise-from-east",
    },
    "fins": {
        "topic": "/cmd",
        "type": "my_msgs/msg/Cmd",
        "fields": ["fin[0]", "fin[1]"],
        "scale": 0.5,
    },
    "thrusters": {
        "topic": "/cmd",
        "type": "my_msgs/msg/Cmd",
        "field": "rpm.value",
        "input_scale": 0.01,
    },
    "dvl": {
        "topic": "/nortek",
        "type": "nortek_msgs/msg/Bottom",
        "fields": ["speed.x", "speed.y", "speed.z"],
        "valid_field": "valid",
        "convention": "ned-frd",
    },
}


def test_field_path_topics_round_trip() -> None:
    topics = parse_topics(TOPICS, "test")
    assert topics["fins"].options == {"fields": ["fin[0]", "fin[1]"], "scale": 0.5}
    assert topics["ahrs"].options["direction"] == "counterclockwise-from-east"
    assert parse_topics(topics_to_toml(topics), "again") == topics


@pytest.mark.parametrize(
    ("role", "table", "message"),
    [
        ("dvl", {"topic": "/d", "fields": ["a", "b"]}, "the DVL needs three paths"),
        ("depth", {"topic": "/d", "fields": ["a"]}, 'did you mean "field"'),
        ("fins", {"topic": "/f", "field": "a", "fields": ["b"]}, "not both"),
        ("depth", {"topic": "/d", "scale": 2.0}, "only applies to values read by field"),
        (
            "ahrs",
            {"topic": "/a", "type": "sensor_msgs/msg/Imu", "unit": "deg"},
            "only applies to a heading value",
        ),
        (
            "thrusters",
            {"topic": "/t", "type": "my/msg/T"},
            r'give field = "NAME" to read a numeric field',
        ),
        ("fins", {"topic": "/f", "fields": ["fin[x]"]}, "must be a field name or path"),
    ],
)
def test_bad_topic_keys_are_one_line(role: str, table: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse_topics({"imu": {"topic": "/imu"}, role: table}, "test")
