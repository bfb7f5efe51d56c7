"""ROS 1, ROS 2 sqlite3 and ROS 2 mcap bags of the same samples give the same streams."""

from __future__ import annotations

import numpy as np
import pytest

from smoother.bag import read_mission
from smoother.config.loader import load_config
from smoother.simulate import BagFormat, DvlMessage, run_scenario
from smoother.simulate.recording import write_mission
from smoother.streams import EventKind
from tests.bag.bagkit import (
    FORMATS,
    MessageMaker,
    assert_same_data,
    bag_path,
    config_with,
    nav_mission,
    write_bag,
)


@pytest.mark.parametrize("fmt", FORMATS)
def test_each_format_reads_back_the_samples_in_hydronav_conventions(tmp_path, fmt):
    messages, expected = nav_mission(MessageMaker(fmt))
    path = write_bag(bag_path(tmp_path, fmt), fmt, messages)
    mission = read_mission([path], config_with())
    assert_same_data(mission.data, expected)
    assert mission.report.findings == ()
    assert mission.paths == (path,)
    stats = {s.role: s for s in mission.report.topics}
    assert stats["imu"].rate_hz == pytest.approx(100.0)
    assert stats["imu"].stamp == "header"
    assert stats["imu"].latency_s == pytest.approx(0.003)
    assert stats["thrusters"].stamp == "log"


def test_split_bags_read_as_one_mission(tmp_path):
    for fmt in FORMATS:
        messages, expected = nav_mission(MessageMaker(fmt), duration_s=4.0)
        cut = int(np.median([m.log_ns for m in messages]))
        first = write_bag(
            bag_path(tmp_path, fmt, "part1"), fmt, [m for m in messages if m.log_ns < cut]
        )
        second = write_bag(
            bag_path(tmp_path, fmt, "part2"), fmt, [m for m in messages if m.log_ns >= cut]
        )
        mission = read_mission([second, first], config_with())
        assert_same_data(mission.data, expected)
        assert mission.report.findings == ()
        assert mission.data.source.endswith("(+1 more)")


def test_overlapping_split_bags_drop_the_repeated_messages(tmp_path):
    messages, expected = nav_mission(MessageMaker("ros1"), duration_s=4.0)
    logs = sorted(m.log_ns for m in messages)
    a, b = logs[len(logs) // 3], logs[2 * len(logs) // 3]
    first = write_bag(tmp_path / "a.bag", "ros1", [m for m in messages if m.log_ns < b])
    second = write_bag(tmp_path / "b.bag", "ros1", [m for m in messages if m.log_ns >= a])
    mission = read_mission([first, second], config_with())
    assert_same_data(mission.data, expected)
    duplicates = [f for f in mission.report.findings if f.check.value == "duplicate"]
    assert {f.role for f in duplicates} == {"imu", "magnetometer", "dvl", "depth", "thrusters"}
    assert all(f.decision.value == "drop" for f in duplicates)


def test_event_stream_of_an_ingested_mission_is_time_ordered(tmp_path):
    messages, _ = nav_mission(MessageMaker("mcap"))
    path = write_bag(bag_path(tmp_path, "mcap"), "mcap", messages)
    data = read_mission([path], config_with()).data
    events = data.events()
    assert np.all(np.diff(events.t_ns) >= 0)
    for kind, stream in (
        (EventKind.IMU, data.imu),
        (EventKind.DVL, data.dvl),
        (EventKind.THRUSTERS, data.thrusters),
    ):
        assert stream is not None
        assert np.all(np.diff(stream.t_ns) > 0)
        rows = events.index[events.kind == int(kind)]
        np.testing.assert_array_equal(rows, np.arange(len(stream)))


@pytest.mark.parametrize("dvl_message", [DvlMessage.TWIST, DvlMessage.A50])
def test_simulator_recordings_read_back_to_its_sensor_data(tmp_path, dvl_message):
    """The simulator's three bag formats give its in-memory SensorData (same seed)."""
    sim = run_scenario("lake-transect", seed=5, duration_s=8.0, dvl_message=dvl_message)
    for fmt in BagFormat:
        out = write_mission(
            tmp_path / fmt.value,
            "lake-transect",
            seed=5,
            duration_s=8.0,
            bag_format=fmt,
            dvl_message=dvl_message,
        )
        mission = read_mission([out.bag], load_config(out.folder / "config.toml"))
        assert_same_data(mission.data, sim.sensor_data)
        unexpected = [f for f in mission.report.findings if f.check.value != "dvl_invalid_flag"]
        assert unexpected == []
