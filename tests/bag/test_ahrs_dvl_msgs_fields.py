"""AHRS sources, Water Linked's dvl_msgs and values by field path, through bags written with
their own message definitions (ROS 1 and ROS 2 mcap: no --msg-dir)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from smoother.bag import Mission, read_mission
from smoother.config.model import GeodeticOrigin
from smoother.errors import BagError
from smoother.quaternions import to_rotation_matrices, yaw
from smoother.rotations import R_FLU_FRD, R_NED_ENU, R_to_quat_wxyz, rpy_to_R
from tests.bag.bagkit import EPOCH_NS, Message, MessageMaker, bag_path, config_with, write_bag
from tests.vehicle_fixtures import falcon_config

IMU = "/imu/data"
SELF_DESCRIBED = ("ros1", "mcap")  # bags that carry every type's definition


def _imu(maker: MessageMaker, n: int = 40, orientation: Any = None) -> list[Message]:
    out = []
    for k in range(n):
        t = EPOCH_NS + k * 10_000_000
        msg = maker.imu(t, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
        if orientation is not None:
            q_xyzw, variances = orientation
            msg.orientation = maker.new(
                "geometry_msgs/msg/Quaternion", **dict(zip("xyzw", q_xyzw, strict=True))
            )
            cov = np.zeros(9)
            cov[[0, 4, 8]] = variances
            msg.orientation_covariance = cov
        out.append(Message(IMU, "sensor_msgs/msg/Imu", t + 1000, msg))
    return out


def _read(
    tmp_path: Path, fmt: str, messages: list[Message], topics: dict[str, Any], **changes: Any
) -> Mission:
    path = write_bag(bag_path(tmp_path, fmt), fmt, messages)
    config = config_with({"imu": {"topic": IMU}, **topics})
    return read_mission([path], dataclasses.replace(config, **changes))


#: An IMU frame yawed 30 deg from north, pitched 5 deg up (NED/FRD), and its ROS form.
R_NED_FRD = rpy_to_R(0.0, math.radians(5.0), math.radians(30.0))
_Q = R_to_quat_wxyz(R_NED_ENU.T @ R_NED_FRD @ R_FLU_FRD)
Q_ENU_FLU_XYZW = (_Q[1], _Q[2], _Q[3], _Q[0])


@pytest.mark.parametrize("fmt", SELF_DESCRIBED)
def test_the_imu_orientation_is_an_ahrs_in_ned_with_its_covariance(tmp_path, fmt) -> None:
    messages = _imu(MessageMaker(fmt), orientation=(Q_ENU_FLU_XYZW, (1e-4, 4e-4, 9e-4)))
    ahrs = _read(tmp_path, fmt, messages, {}).data.ahrs
    assert ahrs is not None and len(ahrs) == 40 and not ahrs.heading_only
    np.testing.assert_allclose(to_rotation_matrices(ahrs.q_ns_wxyz)[0], R_NED_FRD, atol=1e-12)
    np.testing.assert_allclose(ahrs.sigma_rad[0], [0.02, 0.01, 0.03])  # ENU x, y -> NED y, x


def test_an_imu_without_orientation_gives_no_ahrs_and_no_finding(tmp_path) -> None:
    mission = _read(tmp_path, "mcap", _imu(MessageMaker("mcap")), {})
    assert mission.data.ahrs is None
    assert not [f for f in mission.report.findings if f.role == "ahrs"]


def test_magnetic_north_needs_the_declination_and_is_turned_by_it(tmp_path) -> None:
    messages = _imu(MessageMaker("mcap"), orientation=(Q_ENU_FLU_XYZW, (1e-4, 1e-4, 1e-4)))
    topics = {"imu": {"topic": IMU, "north": "magnetic"}}
    with pytest.raises(BagError, match=r"magnetic north .* magnetic_declination_deg in \[origin\]"):
        _read(tmp_path, "mcap", messages, topics)
    (tmp_path / "b").mkdir()
    origin = GeodeticOrigin(58.35, 14.55, magnetic_declination_deg=4.0)
    ahrs = _read(tmp_path / "b", "mcap", messages, topics, origin=origin).data.ahrs
    assert ahrs is not None
    assert math.degrees(float(yaw(ahrs.q_ns_wxyz)[0])) == pytest.approx(34.0)


@pytest.mark.parametrize(
    ("msgtype", "build"),
    [
        ("geometry_msgs/msg/QuaternionStamped", "quaternion"),
        ("geometry_msgs/msg/PoseStamped", "pose"),
        ("geometry_msgs/msg/PoseWithCovarianceStamped", "pose_covariance"),
    ],
)
def test_orientation_messages_feed_the_ahrs(tmp_path, msgtype: str, build: str) -> None:
    maker = MessageMaker("mcap")
    quaternion = maker.new(
        "geometry_msgs/msg/Quaternion", **dict(zip("xyzw", Q_ENU_FLU_XYZW, strict=True))
    )
    messages = _imu(maker)
    for k in range(20):
        t = EPOCH_NS + 5_000_000 + k * 20_000_000
        header = maker.header(t)
        if build == "quaternion":
            msg = maker.new(msgtype, header=header, quaternion=quaternion)
        else:
            pose = maker.new(
                "geometry_msgs/msg/Pose",
                position=maker.new("geometry_msgs/msg/Point", x=0.0, y=0.0, z=0.0),
                orientation=quaternion,
            )
            if build == "pose":
                msg = maker.new(msgtype, header=header, pose=pose)
            else:
                cov = np.zeros(36)
                cov[[21, 28, 35]] = [1e-4, 1e-4, 2.5e-3]
                msg = maker.new(
                    msgtype,
                    header=header,
                    pose=maker.new(
                        "geometry_msgs/msg/PoseWithCovariance", pose=pose, covariance=cov
                    ),
                )
        messages.append(Message("/ahrs", msgtype, t + 1000, msg))
    ahrs = _read(
        tmp_path, "mcap", messages, {"ahrs": {"topic": "/ahrs", "type": msgtype}}
    ).data.ahrs
    assert ahrs is not None and len(ahrs) == 20
    np.testing.assert_allclose(to_rotation_matrices(ahrs.q_ns_wxyz)[3], R_NED_FRD, atol=1e-12)
    expected = [0.01, 0.01, 0.05] if build == "pose_covariance" else [np.nan] * 3
    np.testing.assert_allclose(ahrs.sigma_rad[3], expected)


@pytest.mark.parametrize(
    ("options", "value", "expected_deg"),
    [
        ({"unit": "deg"}, 30.0, 30.0),
        ({"unit": "deg", "direction": "counterclockwise-from-east"}, 60.0, 30.0),
        ({}, math.radians(-170.0), -170.0),
    ],
)
def test_a_heading_value_is_a_heading_only_ahrs(tmp_path, options, value, expected_deg) -> None:
    maker = MessageMaker("ros1")
    messages = _imu(maker)
    messages += [
        Message("/heading", "std_msgs/msg/Float64", EPOCH_NS + k * 50_000_000, maker.float64(value))
        for k in range(8)
    ]
    topics = {"ahrs": {"topic": "/heading", "type": "std_msgs/msg/Float64", **options}}
    ahrs = _read(tmp_path, "ros1", messages, topics).data.ahrs
    assert ahrs is not None and ahrs.heading_only
    assert math.degrees(float(yaw(ahrs.q_ns_wxyz)[0])) == pytest.approx(expected_deg)


def _dvl_msgs(maker: MessageMaker, t: int, valid: bool) -> Any:
    beams = [
        maker.new(
            "dvl_msgs/msg/DVLBeam",
            id=i,
            velocity=0.1,
            distance=4.0 + i if (valid and i != 2) else -1.0,
            rssi=-40.0,
            nsd=-90.0,
            valid=valid and i != 2,
        )
        for i in range(4)
    ]
    cov = (np.diag([1e-4, 4e-4, 9e-4]) if valid else -np.eye(3)).ravel()
    return maker.new(
        "dvl_msgs/msg/DVL",
        header=maker.header(t, "dvl_link"),
        time=120.0,
        velocity=maker.vector3((0.5, -0.1, 0.02)),
        fom=0.002,
        covariance=cov,
        altitude=4.5 if valid else -1.0,
        beams=beams,
        velocity_valid=valid,
        status=0,
        form="json_v3",
    )


def _dvldr(maker: MessageMaker, t: int, k: int) -> Any:
    return maker.new(
        "dvl_msgs/msg/DVLDR",
        header=maker.header(t, "dvl_link"),
        time=0.0,
        position=maker.vector3((0.1 * k, 0.02 * k, 0.0)),
        pos_std=0.01 * k,
        roll=1.0,
        pitch=-2.0,
        yaw=30.0,
        type="dead_reckoning",
        status=0,
        format="json_v3",
    )


@pytest.mark.parametrize("fmt", SELF_DESCRIBED)
def test_dvl_msgs_reports_and_dead_reckoning(tmp_path, fmt) -> None:
    """dvl_msgs/DVL: velocity (ned-frd), covariance, altitude, beams, validity; DVLDR as the
    AHRS (roll, pitch, yaw in degrees)."""
    maker = MessageMaker(fmt)
    messages = _imu(maker)
    for k in range(6):
        t = EPOCH_NS + 20_000_000 + k * 60_000_000
        messages.append(
            Message("/dvl/data", "dvl_msgs/msg/DVL", t + 30_000_000, _dvl_msgs(maker, t, k != 3))
        )
        messages.append(
            Message("/dvl/position", "dvl_msgs/msg/DVLDR", t + 30_000_000, _dvldr(maker, t, k))
        )
    topics = {
        "dvl": {"topic": "/dvl/data", "convention": "ned-frd"},
        "ahrs": {"topic": "/dvl/position", "convention": "ned-frd"},
    }
    mission = _read(tmp_path, fmt, messages, topics)
    dvl = mission.data.dvl
    assert dvl is not None and len(dvl) == 6
    np.testing.assert_allclose(dvl.v_dvl[0], [0.5, -0.1, 0.02])
    np.testing.assert_allclose(dvl.cov_dvl[0], np.diag([1e-4, 4e-4, 9e-4]))
    assert np.all(np.isnan(dvl.cov_dvl[3])) and not dvl.valid[3] and dvl.valid[0]
    assert dvl.altitude[0] == 4.5 and np.isnan(dvl.altitude[3])
    np.testing.assert_allclose(dvl.beam_ranges[0], [4.0, 5.0, np.nan, 7.0])
    ahrs = mission.data.ahrs
    assert ahrs is not None
    np.testing.assert_allclose(
        to_rotation_matrices(ahrs.q_ns_wxyz)[0],
        rpy_to_R(*np.radians([1.0, -2.0, 30.0])),
        atol=1e-12,
    )


def _commands(maker: MessageMaker, n: int = 10) -> list[Message]:
    out = []
    for k in range(n):
        t = EPOCH_NS + 7_000_000 + k * 50_000_000
        msg = maker.new(
            "torpedo_msgs/msg/ControllerCommand",
            header=maker.header(t),
            fin=np.array([1.0, 2.0, -3.0, 4.0]) * (k + 1),
            thruster=50 + k,
        )
        out.append(
            Message("/controller/command", "torpedo_msgs/msg/ControllerCommand", t + 5_000_000, msg)
        )
    return out


def _finned_falcon() -> Any:
    from tests.test_fins import PLANE, RUDDER

    config = falcon_config()
    one = dataclasses.replace(config.vehicle.thrusters[0], name="propeller")
    fins = tuple(
        dataclasses.replace(f, name=f"{f.name}{i}")
        for i, f in enumerate((RUDDER, RUDDER, PLANE, PLANE))
    )
    return dataclasses.replace(config.vehicle, thrusters=(one,), fins=fins)


@pytest.mark.parametrize("fmt", SELF_DESCRIBED)
def test_a_custom_controller_message_feeds_thrusters_and_fins_by_field(tmp_path, fmt) -> None:
    maker = MessageMaker(fmt)
    messages = _imu(maker) + _commands(maker)
    topics: dict[str, dict[str, Any]] = {
        "thrusters": {"topic": "/controller/command", "field": "thruster"},
        "fins": {"topic": "/controller/command", "fields": [f"fin[{i}]" for i in range(4)]},
    }
    path = write_bag(bag_path(tmp_path, fmt), fmt, messages)
    config = dataclasses.replace(
        config_with({"imu": {"topic": IMU}, **topics}), vehicle=_finned_falcon()
    )
    data = read_mission([path], config).data
    assert data.thrusters is not None and data.fins is not None
    np.testing.assert_allclose(data.thrusters.u[:, 0], 50 + np.arange(10))
    np.testing.assert_allclose(data.fins.angle[1], np.radians([2.0, 4.0, -6.0, 8.0]))  # deg -> rad
    np.testing.assert_array_equal(data.fins.t_ns, data.thrusters.t_ns)  # header stamps


def test_a_depth_by_nested_field_path_with_a_scale(tmp_path) -> None:
    maker = MessageMaker("mcap")
    messages = _imu(maker)
    for k in range(10):
        t = EPOCH_NS + 3_000_000 + k * 100_000_000
        pose = maker.new(
            "geometry_msgs/msg/Pose",
            position=maker.new("geometry_msgs/msg/Point", x=0.0, y=0.0, z=-2.5),
            orientation=maker.new("geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=0.0, w=1.0),
        )
        msg = maker.new(
            "geometry_msgs/msg/PoseWithCovarianceStamped",
            header=maker.header(t),
            pose=maker.new(
                "geometry_msgs/msg/PoseWithCovariance", pose=pose, covariance=np.zeros(36)
            ),
        )
        messages.append(Message("/odom", "geometry_msgs/msg/PoseWithCovarianceStamped", t, msg))
    topics = {"depth": {"topic": "/odom", "field": "pose.pose.position.z", "scale": -1.0}}
    depth = _read(tmp_path, "mcap", messages, topics).data.depth
    assert depth is not None
    np.testing.assert_allclose(depth.depth, 2.5)


def test_a_path_that_does_not_exist_names_the_fields_there_are(tmp_path) -> None:
    maker = MessageMaker("mcap")
    messages = _imu(maker) + _commands(maker)
    topics = {"thrusters": {"topic": "/controller/command", "field": "propeller"}}
    with pytest.raises(
        BagError,
        match=r"field 'propeller': torpedo_msgs/msg/ControllerCommand has no field 'propeller'; "
        r"the numeric fields of torpedo_msgs/msg/ControllerCommand are: fin\[0\.\.3\], thruster",
    ):
        _read(tmp_path, "mcap", messages, topics)
    (tmp_path / "b").mkdir()
    with pytest.raises(BagError, match=r"fin has 4 elements: fin\[4\] does not exist"):
        _read(
            tmp_path / "b",
            "mcap",
            messages,
            {"thrusters": {"topic": "/controller/command", "field": "fin[4]"}},
        )


def test_field_paths_of_a_type_the_bag_lacks_come_from_the_msg_dir(tmp_path) -> None:
    """A ROS 2 sqlite3 bag recorded without the controller package's definition: the paths
    are checked against the --msg-dir definition."""
    from tests.bag.bagkit import MSG_DIR

    maker = MessageMaker("sqlite3")
    messages = _imu(maker) + _commands(maker)
    path = write_bag(
        bag_path(tmp_path, "sqlite3"),
        "sqlite3",
        messages,
        without_definitions=["torpedo_msgs/msg/ControllerCommand"],
    )
    config = config_with(
        {"imu": {"topic": IMU}, "thrusters": {"topic": "/controller/command", "field": "thruster"}}
    )
    one_thruster = dataclasses.replace(
        config.vehicle, thrusters=(dataclasses.replace(config.vehicle.thrusters[0], name="p"),)
    )
    config = dataclasses.replace(config, vehicle=one_thruster)
    with pytest.raises(
        BagError, match=r"--msg-dir DIR with DIR/torpedo_msgs/msg/ControllerCommand"
    ):
        read_mission([path], config)
    data = read_mission([path], config, msg_dir=MSG_DIR).data
    assert data.thrusters is not None
    np.testing.assert_allclose(data.thrusters.u[:, 0], 50 + np.arange(10))
