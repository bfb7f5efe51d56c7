"""Broken inputs give one clear line (library and CLI), never a traceback."""

from __future__ import annotations

import dataclasses
import sqlite3
import tomllib
from pathlib import Path

import pytest
import tomli_w
from click.testing import CliRunner

from smoother.bag import read_mission
from smoother.cli import main
from smoother.config.loader import config_to_toml_dict
from smoother.errors import BagError, ConfigError
from tests.bag.bagkit import (
    FORMATS,
    MessageMaker,
    bag_path,
    config_with,
    nav_mission,
    write_bag,
)
from tests.vehicle_fixtures import falcon_config


def _mission_bag(folder: Path, fmt: str, *, drop_topics: tuple[str, ...] = ()) -> Path:
    messages, _ = nav_mission(MessageMaker(fmt), duration_s=2.0)
    kept = [m for m in messages if m.topic not in drop_topics]
    return write_bag(bag_path(folder, fmt), fmt, kept)


def _truncate(path: Path) -> Path:
    target = (
        path if path.is_file() else next(p for p in path.iterdir() if p.suffix in (".db3", ".mcap"))
    )
    data = target.read_bytes()
    target.write_bytes(data[: len(data) // 2])
    return path


def _one_line_error(paths: list[Path], config=None, **kwargs) -> str:
    with pytest.raises(BagError) as err:
        read_mission(paths, config or config_with(), **kwargs)
    message = str(err.value)
    assert "\n" not in message
    return message


@pytest.mark.parametrize(
    ("fmt", "expected"),
    [
        ("ros1", "truncated or its index is damaged"),
        ("sqlite3", "sqlite3 database is damaged"),
        ("mcap", "mcap file is truncated"),
    ],
)
def test_truncated_bag(tmp_path, fmt, expected):
    path = _truncate(_mission_bag(tmp_path, fmt))
    message = _one_line_error([path])
    assert expected in message and str(path) in message


def test_truncated_part_of_a_split_mission_is_named(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    good = _mission_bag(tmp_path / "a", "ros1")
    bad = _truncate(_mission_bag(tmp_path / "b", "ros1"))
    assert _one_line_error([good, bad]).startswith(str(bad))


def test_zero_byte_file_and_not_a_bag(tmp_path):
    empty = tmp_path / "empty.bag"
    empty.write_bytes(b"")
    assert "the file is empty (0 bytes)" in _one_line_error([empty])
    text = tmp_path / "notes.bag"
    text.write_text("mission notes, not a bag\n")
    assert "not a ROS bag" in _one_line_error([text])
    folder = tmp_path / "folder"
    folder.mkdir()
    assert "not a ROS 2 bag folder (no metadata.yaml)" in _one_line_error([folder])
    assert "no such file or folder" in _one_line_error([tmp_path / "missing.bag"])
    assert "no bag given" in _one_line_error([])


def test_mixing_ros1_and_ros2(tmp_path):
    ros1 = _mission_bag(tmp_path, "ros1")
    ros2 = _mission_bag(tmp_path, "mcap")
    assert "cannot mix ROS 1 .bag files and ROS 2 bags" in _one_line_error([ros1, ros2])


@pytest.mark.parametrize("fmt", FORMATS)
def test_empty_bag_has_no_imu(tmp_path, fmt):
    path = write_bag(bag_path(tmp_path, fmt), fmt, [])
    message = _one_line_error([path])
    assert "topic /imu/data of [topics.imu] is not in the bag" in message


def test_bag_without_imu_names_the_expected_topic_and_what_is_there(tmp_path):
    path = _mission_bag(tmp_path, "ros1", drop_topics=("/imu/data",))
    message = _one_line_error([path])
    assert message.startswith(str(path))
    assert "topic /imu/data of [topics.imu] is not in the bag" in message
    assert "it has no imu topic at all" in message


def test_unknown_topic_in_the_config_lists_the_candidates(tmp_path):
    path = _mission_bag(tmp_path, "sqlite3")
    topics = {"imu": {"topic": "/imu/data"}, "dvl": {"topic": "/dvl/data"}}
    message = _one_line_error([path], config_with(topics))
    assert "topic /dvl/data of [topics.dvl] is not in the bag" in message
    assert "dvl topics there: /dvl/twist (geometry_msgs/msg/TwistWithCovarianceStamped)" in message


def test_type_in_the_config_is_checked_against_the_bag(tmp_path):
    path = _mission_bag(tmp_path, "mcap")
    topics = {
        "imu": {"topic": "/imu/data"},
        "dvl": {"topic": "/dvl/twist", "type": "geometry_msgs/msg/TwistStamped"},
    }
    message = _one_line_error([path], config_with(topics))
    assert "is geometry_msgs/msg/TwistWithCovarianceStamped in the bag" in message
    assert 'type = "geometry_msgs/msg/TwistStamped"' in message


def test_a_topic_of_a_type_no_adapter_reads(tmp_path):
    path = _mission_bag(tmp_path, "ros1")
    topics = {"imu": {"topic": "/imu/data"}, "dvl": {"topic": "/imu/mag"}}
    message = _one_line_error([path], config_with(topics))
    assert "/imu/mag is sensor_msgs/msg/MagneticField, which cannot feed dvl" in message


def test_thruster_count_must_match_the_vehicle(tmp_path):
    path = _mission_bag(tmp_path, "ros1")
    four = dataclasses.replace(
        falcon_config().vehicle, thrusters=falcon_config().vehicle.thrusters[:4]
    )
    config = dataclasses.replace(config_with(), vehicle=four)
    message = _one_line_error([path], config)
    assert "messages carry 5 values but the mission needs 4 values, one per thruster" in message
    assert "set channels = [...]" in message


def test_a_config_without_topics(tmp_path):
    path = _mission_bag(tmp_path, "ros1")
    with pytest.raises(ConfigError, match="no \\[topics\\] section: run `hydronav inspect"):
        read_mission([path], falcon_config())


def _write_config(folder: Path) -> Path:
    document = config_to_toml_dict(config_with())
    path = folder / "mission.toml"
    path.write_text(tomli_w.dumps(document))
    assert tomllib.loads(path.read_text())["topics"]["imu"]["topic"] == "/imu/data"
    return path


@pytest.mark.parametrize(
    ("make", "expected"),
    [
        (lambda d: _truncate(_mission_bag(d, "ros1")), "truncated or its index is damaged"),
        (lambda d: d / "missing.bag", "no such file or folder"),
    ],
)
def test_cli_errors_are_one_line_with_exit_code_1(tmp_path, make, expected):
    path = make(tmp_path)
    result = CliRunner().invoke(
        main, ["inspect", str(path), "--config", str(_write_config(tmp_path))]
    )
    assert result.exit_code == 1
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hydronav: error: ")
    assert expected in lines[0]


def test_cli_config_error_is_one_line(tmp_path):
    path = _mission_bag(tmp_path, "ros1")
    config = tmp_path / "bad.toml"
    config.write_text(_write_config(tmp_path).read_text().replace('"/imu/data"', "3"))
    result = CliRunner().invoke(main, ["inspect", str(path), "--config", str(config)])
    assert result.exit_code == 1
    assert result.output.count("\n") == 1 and "topics.imu.topic" in result.output


def test_inspect_of_a_bag_without_imu_reports_it_not_navigable(tmp_path):
    path = _mission_bag(tmp_path, "mcap", drop_topics=("/imu/data",))
    result = CliRunner().invoke(
        main, ["inspect", str(path), "--config", str(_write_config(tmp_path))]
    )
    assert result.exit_code == 0
    assert "no imu topic at all" in " ".join(result.output.split())
    assert "not navigable" in result.output


def test_sqlite3_definitions_marked_unknown(tmp_path):
    path = _mission_bag(tmp_path, "sqlite3")
    with sqlite3.connect(next(path.glob("*.db3"))) as db:
        db.execute(
            "UPDATE message_definitions SET encoding = 'unknown', encoded_message_definition = ''"
            " WHERE topic_type = 'sensor_msgs/msg/FluidPressure'"
        )
    assert "marks some message definitions 'unknown'" in _one_line_error([path])


def test_a_ros1_bag_without_the_bag_suffix(tmp_path):
    path = _mission_bag(tmp_path, "ros1")
    renamed = path.rename(tmp_path / "mission.bag.orig")
    assert "ROS 1 bags end in .bag" in _one_line_error([renamed])
