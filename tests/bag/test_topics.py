"""The [topics] schema: parse_topics accepts the documented keys and explains every mistake."""

from __future__ import annotations

import tomllib
from typing import Any

import pytest
import tomli_w

from smoother.config.loader import config_to_toml_dict, parse_config
from smoother.config.model import Convention
from smoother.config.topics import parse_topics, topics_to_toml
from smoother.errors import ConfigError
from tests.bag.bagkit import TOPICS, config_with

SIMULATOR_SECTION = """
[topics.imu]
topic = "/imu/data"
type = "sensor_msgs/msg/Imu"
convention = "enu-flu"
[topics.magnetometer]
topic = "/imu/mag"
type = "sensor_msgs/msg/MagneticField"
convention = "enu-flu"
[topics.dvl]
topic = "/dvl/data"
type = "waterlinked_a50_ros_driver/msg/DVL"
convention = "enu-flu"
[topics.depth]
topic = "/pressure"
type = "sensor_msgs/msg/FluidPressure"
unit = "Pa"
[topics.thrusters]
topic = "/thrusters/input"
type = "std_msgs/msg/Float64MultiArray"
stamp = "log"
time_offset_s = -0.010
"""


def _parse(section: dict[str, Any]) -> Any:
    return parse_topics(section, "mission.toml")


def test_the_simulator_section_parses_to_specs():
    topics = _parse(tomllib.loads(SIMULATOR_SECTION)["topics"])
    assert list(topics) == ["imu", "magnetometer", "dvl", "depth", "thrusters"]
    assert topics["imu"].convention is Convention.ENU_FLU
    assert topics["dvl"].msgtype == "waterlinked_a50_ros_driver/msg/DVL"
    assert topics["depth"].unit == "Pa"
    assert topics["thrusters"].time_offset_ns == -10_000_000
    assert topics["thrusters"].options == {"stamp": "log"}


def test_ros1_type_names_are_normalised_and_defaults_apply():
    topics = _parse({"imu": {"topic": "/imu", "type": "sensor_msgs/Imu"}})
    spec = topics["imu"]
    assert spec.msgtype == "sensor_msgs/msg/Imu"
    assert spec.convention is Convention.ENU_FLU
    assert spec.time_offset_ns == 0
    assert spec.options == {}


@pytest.mark.parametrize(
    ("section", "expected"),
    [
        ({"dvl": {"topic": "/dvl"}}, "topics.imu: missing"),
        (
            {"imu": {"topic": "/imu"}, "dvll": {"topic": "/d"}},
            'topics.dvll: is not a role: did you mean "dvl"?',
        ),
        (
            {"imu": {"topic": "/imu", "topik": "/x"}},
            'topics.imu.topik: is not a key of [topics.imu]: did you mean "topic"?',
        ),
        ({"imu": {"type": "sensor_msgs/msg/Imu"}}, "topics.imu.topic: missing"),
        (
            {"imu": {"topic": "/imu", "type": "Imu"}},
            "topics.imu.type: must look like package/msg/Name",
        ),
        (
            {"imu": {"topic": "/imu", "type": "std_msgs/msg/Float64"}},
            "std_msgs/msg/Float64 cannot feed imu",
        ),
        (
            {"imu": {"topic": "/imu", "convention": "nwu"}},
            'topics.imu.convention: must be one of "enu-flu", "ned-frd"',
        ),
        (
            {"imu": {"topic": "/imu", "time_offset_s": "10ms"}},
            "topics.imu.time_offset_s: must be a finite number",
        ),
        (
            {"imu": {"topic": "/imu", "stamp": "receive"}},
            'topics.imu.stamp: must be one of "header", "log"',
        ),
        ({"imu": {"topic": "/imu", "unit": "g"}}, "topics.imu.unit: is not a key of [topics.imu]"),
        (
            {"imu": {"topic": "/i"}, "magnetometer": {"topic": "/m", "unit": "gauss"}},
            "'gauss' is not a magnetic field unit",
        ),
        (
            {"imu": {"topic": "/i"}, "depth": {"topic": "/p", "unit": "psi"}},
            "'psi' is neither a pressure unit",
        ),
        (
            {"imu": {"topic": "/i"}, "depth": {"topic": "/p", "field": "Depth!"}},
            "topics.depth.field: must be a field name",
        ),
        (
            {"imu": {"topic": "/i"}, "thrusters": {"topic": "/t", "topics": ["/a", "/b"]}},
            "give either topic",
        ),
        ({"imu": {"topic": "/i"}, "thrusters": {"topics": ["/a", "/a"]}}, "lists a topic twice"),
        (
            {"imu": {"topic": "/i"}, "thrusters": {"topic": "/t", "channels": [0, -1]}},
            "indices >= 0",
        ),
        (
            {"imu": {"topic": "/i"}, "thrusters": {"topic": "/t", "channels": [1, 1]}},
            "uses a channel twice",
        ),
        (
            {"imu": {"topic": "/i"}, "thrusters": {"topic": "/t", "input_scale": 0}},
            "must not be zero",
        ),
        (
            {
                "imu": {"topic": "/i"},
                "thrusters": {"topic": "/t", "type": "mavros_msgs/msg/RCOut", "channels": [0]},
            },
            "pwm_per_unit_input: missing",
        ),
        (
            {
                "imu": {"topic": "/i"},
                "thrusters": {
                    "topic": "/t",
                    "type": "mavros_msgs/RCOut",
                    "pwm_per_unit_input": 4.0,
                },
            },
            "channels: missing",
        ),
        (
            {
                "imu": {"topic": "/i"},
                "thrusters": {
                    "topic": "/t",
                    "type": "std_msgs/msg/Float64MultiArray",
                    "pwm_neutral_us": 1500,
                },
            },
            "only applies to mavros_msgs/msg/RCOut",
        ),
        (
            {
                "imu": {"topic": "/i"},
                "thrusters": {"topics": ["/a"], "type": "std_msgs/msg/Float64MultiArray"},
            },
            "one topic per thruster needs uuv_gazebo_ros_plugins_msgs/msg/FloatStamped",
        ),
    ],
)
def test_mistakes_give_one_line_naming_the_key(section, expected):
    with pytest.raises(ConfigError) as err:
        _parse(section)
    message = str(err.value)
    assert expected in message
    assert message.startswith("mission.toml: topics")
    assert "\n" not in message


def test_a_depth_topic_of_any_type_needs_a_field():
    with pytest.raises(ConfigError, match="give field"):
        _parse({"imu": {"topic": "/i"}, "depth": {"topic": "/d", "type": "bar_msgs/msg/Depth"}})
    spec = _parse(
        {
            "imu": {"topic": "/i"},
            "depth": {"topic": "/d", "type": "bar_msgs/Depth", "field": "depth"},
        }
    )["depth"]
    assert spec.msgtype == "bar_msgs/msg/Depth"
    assert spec.options == {"field": "depth"}


ROUND_TRIP_SECTIONS = [
    TOPICS,
    tomllib.loads(SIMULATOR_SECTION)["topics"],
    {
        "imu": {"topic": "/imu", "convention": "ned-frd", "time_offset_s": 0.002},
        "magnetometer": {"topic": "/mag", "unit": "uT"},
        "depth": {"topic": "/bar30/depth", "type": "std_msgs/msg/Float64", "unit": "m"},
        "thrusters": {
            "topics": ["/rexrov/thrusters/0/input", "/rexrov/thrusters/1/input"],
            "type": "uuv_gazebo_ros_plugins_msgs/msg/FloatStamped",
            "input_scale": 0.001,
        },
    },
    {
        "imu": {"topic": "/mavros/imu/data_raw"},
        "thrusters": {
            "topic": "/mavros/rc/out",
            "type": "mavros_msgs/msg/RCOut",
            "channels": [0, 1, 2, 3, 4],
            "pwm_neutral_us": 1500.0,
            "pwm_per_unit_input": 4.0,
        },
    },
]


@pytest.mark.parametrize("section", ROUND_TRIP_SECTIONS)
def test_topics_to_toml_reads_back_to_the_same_specs(section):
    topics = _parse(section)
    text = tomli_w.dumps({"topics": topics_to_toml(topics)})
    assert _parse(tomllib.loads(text)["topics"]) == topics


def test_the_whole_configuration_round_trips_through_the_loader():
    config = config_with()
    text = tomli_w.dumps(config_to_toml_dict(config))
    assert parse_config(text, source="written.toml").topics == config.topics
