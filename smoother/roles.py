"""What a recorded topic is for: its sensor role, the clock that stamps it, the message types.

Plain data shared by the configuration, which validates ``[topics]`` against it
(:mod:`smoother.config.topics`), and the bag reader, which has one adapter per message
type listed here (:mod:`smoother.bag.adapters`; tests/bag/test_adapters.py checks that the
adapters read exactly these types). It imports nothing of hydronav, so neither side
imports the other through it.
"""

from __future__ import annotations

from collections.abc import Mapping
from enum import StrEnum


class Role(StrEnum):
    """What a topic is used for; the value is its key in ``[topics]``."""

    IMU = "imu"
    MAGNETOMETER = "magnetometer"
    DVL = "dvl"
    DEPTH = "depth"
    THRUSTERS = "thrusters"
    AHRS = "ahrs"
    FINS = "fins"


class Stamp(StrEnum):
    """Which clock gives a topic's measurement time (before ``time_offset_s``)."""

    HEADER = "header"
    LOG = "log"


#: The message types (``pkg/msg/Name``) that can feed each role, in the order messages
#: list them.
MESSAGE_TYPES: Mapping[Role, tuple[str, ...]] = {
    Role.IMU: ("sensor_msgs/msg/Imu",),
    Role.MAGNETOMETER: ("sensor_msgs/msg/MagneticField",),
    Role.DVL: (
        "geometry_msgs/msg/TwistWithCovarianceStamped",
        "geometry_msgs/msg/TwistStamped",
        "waterlinked_a50_ros_driver/msg/DVL",
        "uuv_sensor_ros_plugins_msgs/msg/DVL",
        "marine_acoustic_msgs/msg/Dvl",
        "dvl_msgs/msg/DVL",
    ),
    Role.DEPTH: ("sensor_msgs/msg/FluidPressure", "std_msgs/msg/Float64"),
    Role.THRUSTERS: (
        "std_msgs/msg/Float64MultiArray",
        "uuv_gazebo_ros_plugins_msgs/msg/FloatStamped",
        "mavros_msgs/msg/RCOut",
    ),
    Role.AHRS: (
        "sensor_msgs/msg/Imu",
        "geometry_msgs/msg/QuaternionStamped",
        "geometry_msgs/msg/PoseStamped",
        "geometry_msgs/msg/PoseWithCovarianceStamped",
        "dvl_msgs/msg/DVLDR",
        "std_msgs/msg/Float64",
        "std_msgs/msg/Float32",
    ),
    Role.FINS: ("std_msgs/msg/Float64MultiArray",),
}

#: The roles whose values may come from any message type by field path (``field = "..."``
#: or ``fields = [...]`` in ``[topics.ROLE]``), and how many paths each takes: one
#: (``field``), one per actuator (``fields``, or ``field`` for a single one) or three (the
#: DVL's velocity components).
FIELD_PATH_ROLES: Mapping[Role, str] = {
    Role.DEPTH: "one",
    Role.THRUSTERS: "per-actuator",
    Role.FINS: "per-actuator",
    Role.AHRS: "one",
    Role.DVL: "three",
}
