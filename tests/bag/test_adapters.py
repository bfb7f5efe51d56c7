"""Every adapter: fields, frames, units, validity and stamps, through real bag files."""

from __future__ import annotations

import sqlite3
from functools import partial
from typing import Any

import numpy as np
import pytest

from smoother.bag import Mission, read_mission
from smoother.bag.adapters import ADAPTERS
from smoother.bag.decoders import FieldDecoder, FixedLayoutDecoder, float_layout
from smoother.bag.reader import open_bags
from smoother.bag.selective import selected_messages
from smoother.errors import BagError
from smoother.roles import MESSAGE_TYPES, Role
from smoother.rotations import R_FLU_FRD
from tests.bag.bagkit import (
    EPOCH_NS,
    FORMATS,
    Message,
    MessageMaker,
    bag_path,
    config_with,
    depth_message,
    write_bag,
)

FLU = np.diag(R_FLU_FRD)
IMU = "/imu/data"


def _imu_messages(maker: MessageMaker, n: int = 40) -> list[Message]:
    rng = np.random.default_rng(1)
    out = []
    for k in range(n):
        t = EPOCH_NS + k * 10_000_000
        f = (0.1 * rng.standard_normal(), 0.1 * rng.standard_normal(), 9.81)
        out.append(
            Message(IMU, "sensor_msgs/msg/Imu", t + 1000, maker.imu(t, (0.01, 0.02, 0.03), f))
        )
    return out


def _read(tmp_path, fmt: str, messages: list[Message], topics: dict[str, Any]) -> Mission:
    path = write_bag(bag_path(tmp_path, fmt), fmt, messages)
    return read_mission([path], config_with({"imu": {"topic": IMU}, **topics}))


def _times(n: int, period_ns: int, phase_ns: int = 5_000_000) -> list[int]:
    return [EPOCH_NS + phase_ns + k * period_ns for k in range(n)]


@pytest.mark.parametrize("role", list(Role))
def test_the_adapters_read_exactly_the_message_types_of_each_role(role):
    """The configuration checks ``type`` against :data:`smoother.roles.MESSAGE_TYPES`: the
    adapters of a role must read those types, in that order, and no others."""
    read = tuple(t for a in ADAPTERS if a.role is role for t in a.msgtypes)
    assert read == MESSAGE_TYPES[role]


def test_imu_axes_go_from_flu_to_frd_and_ned_frd_is_kept(tmp_path):
    maker = MessageMaker("ros1")
    messages = _imu_messages(maker)
    flu = _read(tmp_path, "ros1", messages, {}).data.imu
    np.testing.assert_allclose(flu.omega_imu[0], [0.01, -0.02, -0.03])
    np.testing.assert_allclose(flu.f_imu[:, 2], -9.81)
    (tmp_path / "frd").mkdir()
    for m in messages:
        m.msg.linear_acceleration.z = -9.81
    frd = read_mission(
        [write_bag(tmp_path / "frd" / "imu.bag", "ros1", messages)],
        config_with({"imu": {"topic": IMU, "convention": "ned-frd"}}),
    ).data.imu
    np.testing.assert_allclose(frd.omega_imu[0], [0.01, 0.02, 0.03])
    np.testing.assert_allclose(frd.f_imu[:, 2], -9.81)


def test_imu_messages_without_a_field_are_dropped(tmp_path):
    maker = MessageMaker("sqlite3")
    messages = _imu_messages(maker)
    messages[3].msg.angular_velocity_covariance[0] = -1.0
    mission = _read(tmp_path, "sqlite3", messages, {})
    assert len(mission.data.imu) == len(messages) - 1
    assert [f.check.value for f in mission.report.findings] == ["missing_field"]


def test_twist_stamped_dvl(tmp_path):
    maker = MessageMaker("mcap")
    dvl = [
        Message(
            "/dvl/vel",
            "geometry_msgs/msg/TwistStamped",
            t + 2000,
            maker.twist(t, (0.5, 0.1, -0.05)),
        )
        for t in _times(10, 100_000_000)
    ]
    data = _read(tmp_path, "mcap", _imu_messages(maker) + dvl, {"dvl": {"topic": "/dvl/vel"}}).data
    assert data.dvl is not None
    np.testing.assert_allclose(data.dvl.v_dvl, np.tile([0.5, -0.1, 0.05], (10, 1)))
    assert np.all(np.isnan(data.dvl.cov_dvl)) and np.all(data.dvl.valid)
    assert data.dvl.beam_ranges.shape == (10, 0)


def test_a50_report_beams_validity_and_frame(tmp_path):
    maker = MessageMaker("sqlite3")
    dvl = []
    for k, t in enumerate(_times(10, 100_000_000)):
        valid = k != 4
        msg = maker.a50(
            t,
            (0.3, -0.2, 0.1),
            altitude=2.0 if valid else -1.0,
            valid=valid,
            distances=[2.1, 2.2, 2.3, 2.4],
            beam_valid=[True, True, k != 6, True],
        )
        dvl.append(Message("/dvl/data", "waterlinked_a50_ros_driver/msg/DVL", t + 1000, msg))
    mission = _read(
        tmp_path,
        "sqlite3",
        _imu_messages(maker) + dvl,
        {"dvl": {"topic": "/dvl/data", "convention": "ned-frd"}},
    )
    data = mission.data.dvl
    assert data is not None
    np.testing.assert_allclose(data.v_dvl, np.tile([0.3, -0.2, 0.1], (10, 1)))
    assert list(np.flatnonzero(~data.valid)) == [4]
    assert np.isnan(data.altitude[4]) and data.altitude[0] == 2.0
    np.testing.assert_allclose(data.beam_ranges[0], [2.1, 2.2, 2.3, 2.4])
    assert np.isnan(data.beam_ranges[6, 2])
    assert [f.check.value for f in mission.report.findings] == ["dvl_invalid_flag"]


def test_marine_acoustic_dvl_flags_water_track_and_invalid_beams(tmp_path):
    maker = MessageMaker("ros1")
    cov = np.diag([1e-4, 1e-4, 4e-4]).ravel()
    unknown = np.full(9, -1.0)
    dvl = []
    for k, t in enumerate(_times(10, 100_000_000)):
        msg = maker.marine_dvl(
            t,
            (0.4, 0.0, 0.02),
            unknown if k == 1 else cov,
            altitude=3.0,
            mode=2 if k == 2 else 1,
            velocities_valid=k != 3,
            ranges_valid=k != 5,
            ranges=[3.1, 3.2, 3.3, 3.4],
        )
        dvl.append(Message("/dvl", "marine_acoustic_msgs/msg/Dvl", t + 1000, msg))
    mission = _read(tmp_path, "ros1", _imu_messages(maker) + dvl, {"dvl": {"topic": "/dvl"}})
    data = mission.data.dvl
    assert data is not None
    assert list(np.flatnonzero(~data.valid)) == [2, 3]
    checks = sorted(f.check.value for f in mission.report.findings)
    assert checks == ["dvl_invalid_flag", "dvl_water_track"]
    assert np.all(np.isnan(data.cov_dvl[1])) and data.cov_dvl[0, 2, 2] == pytest.approx(4e-4)
    assert np.all(np.isnan(data.beam_ranges[5])) and data.beam_ranges[0, 3] == 3.4
    np.testing.assert_allclose(data.v_dvl[0], [0.4, 0.0, -0.02])


@pytest.mark.parametrize("fmt", FORMATS)
def test_depth_from_float64_and_from_a_stamped_depth_field(tmp_path, fmt):
    maker = MessageMaker(fmt)
    plain = [
        Message("/depth", "std_msgs/msg/Float64", t, maker.float64(250.0 + k))
        for k, t in enumerate(_times(10, 100_000_000))
    ]
    stamped = [
        Message(
            "/bar30", "pressure_sensor_msgs/msg/Depth", t + 4000, depth_message(maker, t, 2.5 + k)
        )
        for k, t in enumerate(_times(10, 100_000_000))
    ]
    imu = _imu_messages(maker)
    data = _read(tmp_path, fmt, imu + plain, {"depth": {"topic": "/depth", "unit": "cm"}}).data
    assert data.depth is not None
    np.testing.assert_allclose(data.depth.depth, 2.5 + 0.01 * np.arange(10))
    np.testing.assert_array_equal(data.depth.t_ns, _times(10, 100_000_000))
    (tmp_path / "field").mkdir()
    path = write_bag(bag_path(tmp_path / "field", fmt), fmt, imu + stamped)
    topics = {"imu": {"topic": IMU}, "depth": {"topic": "/bar30", "field": "depth"}}
    data = read_mission([path], config_with(topics)).data
    assert data.depth is not None
    np.testing.assert_allclose(data.depth.depth, 2.5 + np.arange(10))
    np.testing.assert_array_equal(data.depth.t_ns, _times(10, 100_000_000))


def test_float_stamped_thrusters_are_merged_with_zero_order_hold(tmp_path):
    maker = MessageMaker("mcap")
    topics = [f"/rexrov/thrusters/{i}/input" for i in range(5)]
    messages = _imu_messages(maker)
    for i, topic in enumerate(topics):
        for k, t in enumerate(_times(5, 50_000_000, phase_ns=1_000_000 * (i + 1))):
            value = 100.0 * i + k
            messages.append(
                Message(
                    topic,
                    "uuv_gazebo_ros_plugins_msgs/msg/FloatStamped",
                    t + 500,
                    maker.float_stamped(t, value),
                )
            )
    mission = _read(
        tmp_path,
        "mcap",
        messages,
        {
            "thrusters": {
                "topics": topics,
                "type": "uuv_gazebo_ros_plugins_msgs/FloatStamped",
                "input_scale": 0.1,
            }
        },
    )
    thr = mission.data.thrusters
    assert thr is not None
    # the last thruster first reports at phase 5 ms: stamps before it are dropped
    assert thr.t_ns[0] == EPOCH_NS + 5_000_000
    np.testing.assert_allclose(thr.u[0], [0.0, 10.0, 20.0, 30.0, 40.0])
    np.testing.assert_allclose(thr.u[-1], [0.4, 10.4, 20.4, 30.4, 40.4])
    assert len(thr) == 1 + 4 * 5
    assert "thrusters:thruster_start" in {
        f"{f.role}:{f.check.value}" for f in mission.report.findings
    }


def test_float_stamped_topics_must_match_the_vehicle(tmp_path):
    maker = MessageMaker("mcap")
    with pytest.raises(BagError, match="topics lists 2 topics but the vehicle has 5 thrusters"):
        _read(tmp_path, "mcap", _imu_messages(maker), {"thrusters": {"topics": ["/a", "/b"]}})


def test_rcout_pwm_map_and_disabled_outputs(tmp_path):
    maker = MessageMaker("ros1")
    rc = [
        Message(
            "/mavros/rc/out",
            "mavros_msgs/msg/RCOut",
            t,
            maker.rcout(t, [1100, 1300, 1500, 1700, 1900, 0, 0, 1234]),
        )
        for t in _times(10, 50_000_000)
    ]
    rc[2].msg.channels[7] = 0
    topics = {
        "thrusters": {
            "topic": "/mavros/rc/out",
            "type": "mavros_msgs/msg/RCOut",
            "channels": [0, 1, 2, 3, 7],
            "pwm_per_unit_input": 4.0,
        }
    }
    mission = _read(tmp_path, "ros1", _imu_messages(maker) + rc, topics)
    thr = mission.data.thrusters
    assert thr is not None
    np.testing.assert_allclose(thr.u[0], [-100.0, -50.0, 0.0, 50.0, -66.5])
    assert thr.u[2, 4] == 0.0
    found = {f.check.value: f for f in mission.report.findings}
    assert found["thruster_range"].decision.value == "repair"


def test_multiarray_channels_scale_and_bad_lengths(tmp_path):
    maker = MessageMaker("sqlite3")
    arrays = [
        Message(
            "/cmd",
            "std_msgs/msg/Float64MultiArray",
            t,
            maker.multiarray([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]),
        )
        for t in _times(10, 50_000_000)
    ]
    arrays[5] = Message(
        "/cmd", "std_msgs/msg/Float64MultiArray", arrays[5].log_ns, maker.multiarray([0.1, 0.2])
    )
    topics = {
        "thrusters": {
            "topic": "/cmd",
            "channels": [6, 5, 4, 3, 2],
            "input_scale": 100.0,
            "stamp": "log",
        }
    }
    mission = _read(tmp_path, "sqlite3", _imu_messages(maker) + arrays, topics)
    thr = mission.data.thrusters
    assert thr is not None and len(thr) == 9
    np.testing.assert_allclose(thr.u[0], [70.0, 60.0, 50.0, 40.0, 30.0])
    found = {f.check.value: f for f in mission.report.findings}
    assert found["thruster_count"].decision.value == "drop" and found["thruster_count"].count == 1


def test_magnetometer_units_and_axes(tmp_path):
    maker = MessageMaker("mcap")
    mag = [
        Message("/mag", "sensor_msgs/msg/MagneticField", t, maker.mag(t, (0.2, 0.05, -0.45)))
        for t in _times(20, 10_000_000)
    ]
    data = _read(
        tmp_path,
        "mcap",
        _imu_messages(maker) + mag,
        {"magnetometer": {"topic": "/mag", "unit": "G"}},
    ).data
    assert data.mag is not None
    np.testing.assert_allclose(data.mag.m_mag[0], [20e-6, -5e-6, 45e-6])


@pytest.mark.parametrize("fmt", FORMATS)
def test_fixed_layout_decoding_equals_deserialising(tmp_path, fmt):
    """Frame ids of every length (CDR alignment) give the same columns both ways."""
    maker = MessageMaker(fmt)
    rng = np.random.default_rng(7)
    messages = []
    for k in range(60):
        t = EPOCH_NS + k * 10_000_000 + int(rng.integers(0, 999))
        frame = "i" * (k % 11)
        omega, f = rng.standard_normal(3), rng.standard_normal(3)
        messages.append(
            Message(IMU, "sensor_msgs/msg/Imu", t + 1, maker.imu(t, omega, f, frame_id=frame))
        )
    path = write_bag(bag_path(tmp_path, fmt), fmt, messages)
    paths = ("angular_velocity.z", "linear_acceleration.x", "linear_acceleration_covariance[0]")
    with open_bags([path]) as bags:
        store = bags.typestore
        layout = float_layout(store, "sensor_msgs/msg/Imu", ros2=bags.is_ros2)
        assert layout is not None
        fixed = FixedLayoutDecoder(IMU, layout, paths, ros2=bags.is_ros2)
        deserialize = store.deserialize_cdr if bags.is_ros2 else store.deserialize_ros1
        field = FieldDecoder(
            IMU, partial(deserialize, typename="sensor_msgs/msg/Imu"), paths, header=True
        )
        for _, log_ns, raw in selected_messages(bags, bags.connections(IMU)):
            fixed.feed(log_ns, raw)
            field.feed(log_ns, raw)
        a, b = fixed.finish(), field.finish()
        assert float_layout(store, "std_msgs/msg/Header", ros2=bags.is_ros2) is None
    np.testing.assert_array_equal(a.log_ns, b.log_ns)
    assert a.header_ns is not None and b.header_ns is not None
    np.testing.assert_array_equal(a.header_ns, b.header_ns)
    np.testing.assert_array_equal(a.values, b.values)
    np.testing.assert_array_equal(a.header_ns, [m.log_ns - 1 for m in messages])


def test_a_damaged_message_is_a_clear_error(tmp_path):
    maker = MessageMaker("sqlite3")
    path = write_bag(bag_path(tmp_path, "sqlite3"), "sqlite3", _imu_messages(maker))
    database = next(path.glob("*.db3"))
    with sqlite3.connect(database) as db:
        db.execute("UPDATE messages SET data = substr(data, 1, 40) WHERE id = 3")
    with pytest.raises(BagError, match="topic /imu/data: some messages are not laid out"):
        read_mission([path], config_with({"imu": {"topic": IMU}}))
