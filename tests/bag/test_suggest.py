"""Auto-detection proposes a [topics] section that parses and reads the mission."""

from __future__ import annotations

import dataclasses
import tomllib
from typing import Any

from click.testing import CliRunner

from smoother.bag import inspect_bags, read_mission
from smoother.bag.reader import TopicInfo
from smoother.bag.suggest import suggest_topics, suggestion_toml
from smoother.cli import main
from smoother.config.topics import parse_topics
from tests.bag.bagkit import (
    Message,
    MessageMaker,
    assert_same_data,
    bag_path,
    nav_mission,
    write_bag,
)
from tests.vehicle_fixtures import falcon_config


def _section(text: str) -> dict[str, Any]:
    section: dict[str, Any] = tomllib.loads(text)["topics"]
    return section


def test_suggestion_for_a_mission_with_a_camera_and_a_second_imu(tmp_path):
    maker = MessageMaker("mcap")
    messages, expected = nav_mission(maker)
    extra = [m for m in messages if m.topic == "/imu/data"][:20]
    messages += [Message("/xsens/imu", m.msgtype, m.log_ns + 1, m.msg) for m in extra]
    messages += [
        Message("/camera/image_raw", "sensor_msgs/msg/Image", m.log_ns + 2, maker.image(0, 3000))
        for m in extra[:5]
    ]
    path = write_bag(bag_path(tmp_path, "mcap"), "mcap", messages)
    result = inspect_bags([path])
    text = result.suggested_toml
    section = _section(text)
    assert section["imu"]["topic"] == "/imu/data"
    assert "other candidates: /xsens/imu (sensor_msgs/msg/Imu, 20 messages; name has imu" in text
    assert section["dvl"]["topic"] == "/dvl/twist"
    assert section["depth"] == {
        "topic": "/pressure",
        "type": "sensor_msgs/msg/FluidPressure",
        "convention": "enu-flu",
        "unit": "Pa",
    }
    assert section["thrusters"]["stamp"] == "log"
    topics = parse_topics(section, "suggested")
    config = dataclasses.replace(falcon_config(), topics=topics)
    # the proposal lacks the thruster latency (time_offset_s) the mission was written with
    data = read_mission([path], config).data
    assert_same_data(
        dataclasses.replace(data, thrusters=None), dataclasses.replace(expected, thrusters=None)
    )
    roles = {t.topic: t.role for t in result.topics}
    assert roles["/camera/image_raw"] is None and roles["/imu/data"] == "imu"


def test_driver_messages_are_detected():
    topics = {
        t.topic: t
        for t in [
            TopicInfo("/mavros/imu/data", "sensor_msgs/msg/Imu", 1000),
            TopicInfo("/dvl/data", "waterlinked_a50_ros_driver/msg/DVL", 100),
            TopicInfo("/cmd_vel", "geometry_msgs/msg/TwistStamped", 100),
            TopicInfo("/bar30/depth", "std_msgs/msg/Float64", 100),
            TopicInfo("/mavros/rc/out", "mavros_msgs/msg/RCOut", 100),
        ]
    }
    suggestion = suggest_topics(topics, source="bag", thruster_count=8)
    section = _section(suggestion_toml(suggestion))
    assert section["dvl"]["convention"] == "ned-frd"
    assert section["depth"]["unit"] == "m" and section["depth"]["stamp"] == "log"
    assert section["thrusters"]["channels"] == list(range(8))
    assert section["thrusters"]["pwm_per_unit_input"] == 400.0
    assert set(parse_topics(section, "suggested")) == {"imu", "dvl", "depth", "thrusters"}
    assert suggestion.missing == ("magnetometer",)


def test_per_thruster_topics_are_in_natural_order():
    topics = {
        f"/rexrov/thrusters/{i}/input": TopicInfo(
            f"/rexrov/thrusters/{i}/input", "uuv_gazebo_ros_plugins_msgs/msg/FloatStamped", 50
        )
        for i in (10, 2, 0, 1)
    }
    topics["/rexrov/imu"] = TopicInfo("/rexrov/imu", "sensor_msgs/msg/Imu", 500)
    section = _section(suggestion_toml(suggest_topics(topics, source="bag")))
    assert section["thrusters"]["topics"] == [
        "/rexrov/thrusters/0/input",
        "/rexrov/thrusters/1/input",
        "/rexrov/thrusters/2/input",
        "/rexrov/thrusters/10/input",
    ]
    assert "topic" not in section["thrusters"]
    parse_topics(section, "suggested")


def test_a_bag_without_imu_says_so_in_the_proposal():
    text = suggestion_toml(suggest_topics({}, source="empty.bag"))
    assert "# no imu topic found (required" in text
    assert tomllib.loads(text) == {}


def test_cli_prints_only_the_toml(tmp_path):
    messages, _ = nav_mission(MessageMaker("ros1"), duration_s=1.0)
    path = write_bag(bag_path(tmp_path, "ros1"), "ros1", messages)
    result = CliRunner().invoke(main, ["inspect", str(path), "--suggest-config"])
    assert result.exit_code == 0
    assert set(_section(result.output)) == {"imu", "magnetometer", "dvl", "depth", "thrusters"}
