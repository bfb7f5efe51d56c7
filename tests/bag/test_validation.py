"""Each kind of bad data gets its documented decision: repair, drop, flag, keep or fail."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest

from smoother.bag import Mission, read_mission
from smoother.errors import BagError, ConfigError
from smoother.rotations import R_FLU_FRD
from smoother.streams import SensorData
from tests.bag.bagkit import (
    NS,
    TOPICS,
    Message,
    MessageMaker,
    assert_same_data,
    bag_path,
    config_with,
    nav_mission,
    restamped,
    stamp_of,
    write_bag,
)

FMT = "mcap"


@pytest.fixture
def maker() -> MessageMaker:
    return MessageMaker(FMT)


def _read(tmp_path, messages: list[Message], topics: dict[str, Any] | None = None) -> Mission:
    path = write_bag(bag_path(tmp_path, FMT), FMT, messages)
    return read_mission([path], config_with(topics))


def _checks(mission: Mission) -> dict[str, Any]:
    return {f"{f.role}:{f.check.value}": f for f in mission.report.findings}


def _of(messages: list[Message], topic: str) -> list[int]:
    return [i for i, m in enumerate(messages) if m.topic == topic]


def _without(expected: SensorData, name: str, rows: list[int]) -> SensorData:
    from smoother.bag.validation import take

    stream = getattr(expected, name)
    keep = np.ones(len(stream), dtype=bool)
    keep[rows] = False
    return SensorData(**{**expected.__dict__, name: take(stream, keep)})


def test_out_of_order_stamps_are_sorted(tmp_path, maker):
    messages, expected = nav_mission(maker)
    imu = _of(messages, "/imu/data")
    late = messages[imu[50]]
    messages[imu[50]] = Message(late.topic, late.msgtype, messages[imu[53]].log_ns + 1, late.msg)
    mission = _read(tmp_path, messages)
    assert_same_data(mission.data, expected)
    finding = _checks(mission)["imu:out_of_order"]
    assert finding.decision.value == "repair" and finding.count == 1


def test_exact_duplicates_are_dropped_and_conflicting_stamps_keep_the_first(tmp_path, maker):
    messages, expected = nav_mission(maker)
    imu = _of(messages, "/imu/data")
    copies = [
        Message(m.topic, m.msgtype, m.log_ns + 1, m.msg) for m in (messages[i] for i in imu[10:15])
    ]
    other = maker.imu(stamp_of(messages[imu[20]]), (1.0, 2.0, 3.0), (0.0, 0.0, 9.0))
    conflicting = Message("/imu/data", "sensor_msgs/msg/Imu", messages[imu[20]].log_ns + 1, other)
    mission = _read(tmp_path, [*messages, *copies, conflicting])
    assert_same_data(mission.data, expected)
    found = _checks(mission)
    assert found["imu:duplicate"].count == 5 and found["imu:duplicate"].decision.value == "drop"
    assert found["imu:conflicting_stamp"].count == 1


@pytest.mark.parametrize("topic", ["/imu/data", "/dvl/twist"])
def test_a_clock_jump_is_repaired_from_the_log_time(tmp_path, maker, topic):
    messages, expected = nav_mission(maker)
    rows = _of(messages, topic)
    start = len(rows) // 2
    for i in rows[start:]:
        messages[i] = restamped(maker, messages[i], stamp_of(messages[i]) + 50 * NS)
    mission = _read(tmp_path, messages)
    assert_same_data(mission.data, expected)
    role = "imu" if topic == "/imu/data" else "dvl"
    jump = _checks(mission)[f"{role}:clock_jump"]
    assert jump.decision.value == "repair"
    assert jump.count == len(rows) - start
    assert "+50.000 s" in jump.message


def test_a_recorder_stall_is_not_a_clock_jump(tmp_path, maker):
    """1.5 s of messages written late in one burst keep their header stamps."""
    messages, expected = nav_mission(maker)
    start = messages[0].log_ns + NS // 2
    release = start + 3 * NS // 2
    messages = [
        Message(m.topic, m.msgtype, release - (release - m.log_ns) // 1000, m.msg)
        if start <= m.log_ns < release
        else m
        for m in messages
    ]
    mission = _read(tmp_path, messages)
    # thruster inputs are stamped with log time, so the stall moves them
    assert_same_data(
        SensorData(**{**mission.data.__dict__, "thrusters": None}),
        SensorData(**{**expected.__dict__, "thrusters": None}),
    )
    assert not [f for f in mission.report.findings if f.role != "thrusters"]


def test_an_isolated_wild_stamp_is_dropped(tmp_path, maker):
    messages, expected = nav_mission(maker)
    dvl = _of(messages, "/dvl/twist")
    messages[dvl[7]] = restamped(maker, messages[dvl[7]], stamp_of(messages[dvl[7]]) + 1000 * NS)
    mission = _read(tmp_path, messages)
    assert_same_data(mission.data, _without(expected, "dvl", [7]))
    assert _checks(mission)["dvl:stamp_spike"].count == 1


def test_zero_stamps_fall_back_to_log_time_or_are_dropped(tmp_path, maker):
    messages, expected = nav_mission(maker)
    dvl = _of(messages, "/dvl/twist")
    for i in dvl:
        messages[i] = restamped(maker, messages[i], 0)
    depth = _of(messages, "/pressure")
    for i in depth[:2]:
        messages[i] = restamped(maker, messages[i], 0)
    mission = _read(tmp_path, messages)
    assert mission.data.dvl is not None and expected.dvl is not None
    np.testing.assert_array_equal(mission.data.dvl.t_ns, expected.dvl.t_ns + 6_000_000)
    found = _checks(mission)
    assert found["dvl:zero_stamps"].decision.value == "repair"
    assert found["depth:zero_stamps"].decision.value == "drop"
    assert_same_data(
        SensorData(imu=mission.data.imu, depth=mission.data.depth),
        SensorData(imu=expected.imu, depth=_without(expected, "depth", [0, 1]).depth),
    )
    stats = mission.report.for_role("dvl")
    assert stats is not None and stats.stamp == "log"


def test_a_topic_stamped_with_another_clock_is_put_on_the_imu_clock(tmp_path, maker):
    messages, expected = nav_mission(maker)
    boot = messages[0].log_ns - 250 * NS
    for i in _of(messages, "/dvl/twist"):
        messages[i] = restamped(maker, messages[i], stamp_of(messages[i]) - boot)
    mission = _read(tmp_path, messages)
    assert mission.data.dvl is not None and expected.dvl is not None
    # log = stamp + 6 ms, the recorder and the IMU share a clock: log time as it is
    np.testing.assert_array_equal(mission.data.dvl.t_ns, expected.dvl.t_ns + 6_000_000)
    found = _checks(mission)["dvl:clock_offset"]
    assert found.decision.value == "repair" and "s behind the IMU's clock" in found.message


def test_log_times_follow_the_imu_clock_when_the_recorder_clock_differs(tmp_path, maker):
    """IMU and DVL stamped by a synchronised clock, the recorder 40 s off: log-time topics shift."""
    messages, expected = nav_mission(maker)
    messages = [Message(m.topic, m.msgtype, m.log_ns + 40 * NS, m.msg) for m in messages]
    mission = _read(tmp_path, messages)
    header_stamped = SensorData(**{**expected.__dict__, "thrusters": None})
    assert_same_data(SensorData(**{**mission.data.__dict__, "thrusters": None}), header_stamped)
    # the shift is the IMU's median latency: the 40 s plus its 3 ms transport delay
    thrusters, wanted = mission.data.thrusters, expected.thrusters
    assert thrusters is not None and wanted is not None
    np.testing.assert_array_equal(thrusters.t_ns, wanted.t_ns - 3_000_000)
    found = _checks(mission)["thrusters:clock_offset"]
    assert "differs from the IMU's by +40.0 s" in found.message


def test_nan_samples_are_dropped_and_nan_dvl_reports_flagged(tmp_path, maker):
    messages, expected = nav_mission(maker)
    imu = _of(messages, "/imu/data")
    messages[imu[5]].msg.linear_acceleration.y = float("nan")
    messages[_of(messages, "/pressure")[3]].msg.fluid_pressure = float("inf")
    messages[_of(messages, "/dvl/twist")[4]].msg.twist.twist.linear.x = float("nan")
    mission = _read(tmp_path, messages)
    found = _checks(mission)
    assert found["imu:non_finite"].decision.value == "drop"
    assert found["depth:non_finite"].decision.value == "drop"
    assert found["dvl:non_finite"].decision.value == "flag"
    assert len(mission.data.imu) == len(expected.imu) - 1
    dvl = mission.data.dvl
    assert dvl is not None and len(dvl) == len(expected.dvl or ()) and not dvl.valid[4]
    assert dvl.valid.sum() == len(dvl) - 1


def test_dvl_sentinels_and_zero_velocities_are_flagged_not_removed(tmp_path, maker):
    messages, _ = nav_mission(maker)
    dvl = _of(messages, "/dvl/twist")
    messages[dvl[2]].msg.twist.twist.linear.x = -32.768
    linear = messages[dvl[3]].msg.twist.twist.linear
    linear.x = linear.y = linear.z = 0.0
    messages[dvl[8]].msg.twist.twist.linear.y = 25.0
    mission = _read(tmp_path, messages)
    found = _checks(mission)
    for check in ("dvl_sentinel", "dvl_zero_velocity", "dvl_implausible"):
        assert found[f"dvl:{check}"].decision.value == "flag"
        assert found[f"dvl:{check}"].count == 1
    stream = mission.data.dvl
    assert stream is not None
    assert list(np.flatnonzero(~stream.valid)) == [2, 3, 8]
    stats = mission.report.for_role("dvl")
    assert stats is not None and stats.invalid == 3


def test_gaps_longer_than_three_periods_are_reported(tmp_path, maker):
    messages, _ = nav_mission(maker)
    dvl = _of(messages, "/dvl/twist")
    gone = set(dvl[10:18])
    mission = _read(tmp_path, [m for i, m in enumerate(messages) if i not in gone])
    gap = _checks(mission)["dvl:gap"]
    assert gap.decision.value == "keep" and gap.count == 1
    stats = mission.report.for_role("dvl")
    assert stats is not None and stats.gap_count == 1
    # configured DVL rate: 8 Hz (falcon.toml); the pause spans 9 periods of 0.1 s
    assert stats.gaps[0].duration_ns == 900_000_000


def test_imu_plausibility(tmp_path, maker):
    messages, _ = nav_mission(maker)
    imu = _of(messages, "/imu/data")
    for i in imu[:40]:
        messages[i].msg.angular_velocity.x = 8.7  # the gyro clips at +-8.7 rad/s (500 deg/s)
    mission = _read(tmp_path, messages)
    saturated = _checks(mission)["imu:saturated"]
    assert saturated.decision.value == "keep" and saturated.count == 40

    in_g, _ = nav_mission(maker)
    for i in _of(in_g, "/imu/data"):
        acc = in_g[i].msg.linear_acceleration
        acc.x, acc.y, acc.z = acc.x / 9.81, acc.y / 9.81, acc.z / 9.81
    with pytest.raises(
        BagError, match=r'is 1 m/s\^2 read as m/s\^2, not gravity .*: set accel_unit = "g"'
    ):
        _read(tmp_path / "g", in_g)


def test_an_imu_in_frd_declared_flu_fails_upside_down(tmp_path, maker):
    messages, _ = nav_mission(maker)
    flip = np.diag(R_FLU_FRD)
    for i in _of(messages, "/imu/data"):
        acc = messages[i].msg.linear_acceleration
        acc.y, acc.z = acc.y * flip[1], acc.z * flip[2]
    with pytest.raises(BagError, match=r"gravity points up in the body.*check convention"):
        _read(tmp_path, messages)
    topics = {**TOPICS, "imu": {**TOPICS["imu"], "convention": "ned-frd"}}
    assert _read(tmp_path / "ok", messages, topics).report.failures == ()


def test_pressure_in_kpa_fails_with_the_unit_to_set(tmp_path, maker):
    messages, expected = nav_mission(maker)
    for i in _of(messages, "/pressure"):
        messages[i].msg.fluid_pressure /= 1000.0
    with pytest.raises(BagError, match=re.escape('set unit = "kPa" in [topics.depth]')):
        _read(tmp_path, messages)
    topics = {**TOPICS, "depth": {**TOPICS["depth"], "unit": "kPa"}}
    mission = _read(tmp_path / "kpa", messages, topics)
    assert mission.data.depth is not None and expected.depth is not None
    np.testing.assert_allclose(mission.data.depth.depth, expected.depth.depth, atol=1e-9)


def test_magnetometer_in_microtesla_fails_with_the_unit_to_set(tmp_path, maker):
    messages, expected = nav_mission(maker)
    for i in _of(messages, "/imu/mag"):
        field = messages[i].msg.magnetic_field
        field.x, field.y, field.z = field.x * 1e6, field.y * 1e6, field.z * 1e6
    with pytest.raises(BagError, match=re.escape('set unit = "uT" in [topics.magnetometer]')):
        _read(tmp_path, messages)
    topics = {**TOPICS, "magnetometer": {**TOPICS["magnetometer"], "unit": "uT"}}
    mission = _read(tmp_path / "ut", messages, topics)
    assert mission.data.mag is not None and expected.mag is not None
    np.testing.assert_allclose(mission.data.mag.m_mag, expected.mag.m_mag, rtol=1e-12)


def test_header_less_topics_use_log_time(tmp_path, maker):
    messages, expected = nav_mission(maker)
    topics = {**TOPICS, "thrusters": {"topic": "/thrusters/input", "time_offset_s": -0.010}}
    mission = _read(tmp_path, messages, topics)
    assert_same_data(mission.data, expected)
    note = _checks(mission)["thrusters:log_time"]
    assert note.decision.value == "keep" and "-0.010 s" in note.message
    header = {**TOPICS, "thrusters": {"topic": "/thrusters/input", "stamp": "header"}}
    with pytest.raises(
        ConfigError, match='stamp = "header" but topic /thrusters/input has no header'
    ):
        _read(tmp_path / "header", messages, header)


def test_read_mission_reports_progress(tmp_path, maker):
    messages, _ = nav_mission(maker)
    path = write_bag(bag_path(tmp_path, FMT), FMT, messages)
    calls: list[tuple[int, int]] = []
    read_mission([path], config_with(), progress=lambda done, total: calls.append((done, total)))
    assert calls[-1] == (len(messages), len(messages))
