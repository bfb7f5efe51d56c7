"""Choices of a simulation run that the command line offers (no heavy imports here)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from smoother.errors import ScenarioError

#: Default rate of truth.tum / truth.csv (Hz); the in-memory truth keeps every grid step.
TRUTH_FILE_RATE_HZ = 20.0


class BagFormat(Enum):
    """Recording formats of ``hydronav simulate --format``."""

    ROS1 = "ros1"
    ROS2_SQLITE3 = "ros2-sqlite3"
    ROS2_MCAP = "ros2-mcap"

    @property
    def is_ros1(self) -> bool:
        """Whether this is a ROS 1 bag."""
        return self is BagFormat.ROS1

    def bag_name(self) -> str:
        """File (ROS 1) or folder (ROS 2) name of the bag inside the output folder."""
        return "mission.bag" if self.is_ros1 else "mission"


class DvlMessage(Enum):
    """Which DVL message the bag carries."""

    TWIST = "twist"  # geometry_msgs/TwistWithCovarianceStamped on /dvl/twist
    A50 = "a50"  # waterlinked_a50_ros_driver/DVL on /dvl/data
    DVL_MSGS = "dvl-msgs"  # dvl_msgs/DVL on /dvl/data and dvl_msgs/DVLDR on /dvl/position


#: The magnetometer calibration recordings (:mod:`smoother.simulate.mag_dance`).
DANCES: tuple[str, ...] = ("mag-dance", "mag-dance-yaw")

#: Topics whose header clock ``Quirks.clock_offsets_s`` may shift (roles of the recording).
CLOCK_OFFSET_ROLES = ("imu", "magnetometer", "dvl", "depth")


@dataclass(frozen=True)
class Quirks:
    """Conventions a recording from elsewhere gets wrong, on request (default: none).

    The bag is written with them; ``config.toml`` beside it still states the
    default conventions (SI units, header stamps, the configured DVL mounting),
    as a configuration written before anyone looked at the data would:

    - ``gyro_unit``: ``angular_velocity`` published in ``"deg/s"`` (covariance
      in deg^2/s^2) instead of rad/s;
    - ``accel_unit``: ``linear_acceleration`` published in ``"g"``
      (9.80665 m/s^2) instead of m/s^2;
    - ``pressure_unit``: ``fluid_pressure`` published in ``"kPa"`` (or any pressure
      unit of :mod:`smoother.config.units`) instead of Pa;
    - ``zero_imu_stamps``: every IMU header stamp is zero (a driver that never
      sets it): only the log time is left;
    - ``clock_offsets_s``: ``(role, seconds)`` pairs: that topic's header stamps
      run on another clock, ``seconds`` ahead of the others (e.g. a sensor's
      boot time); roles of :data:`CLOCK_OFFSET_ROLES`;
    - ``dvl_rotation_rpy_deg``: the DVL is mounted rotated by these roll, pitch,
      yaw angles (deg) relative to the configured mounting:
      ``R_b_dvl,true = R_b_dvl,configured R(rpy)``;
      ``state_true_mounting`` writes the true one into ``config.toml``;
    - ``dvl_head_rotated``: that rotation is the transducer head's own (a DVL mounted
      turned on its bracket: its beams turn with its velocity frame) instead of a
      driver's frame convention (the reported velocity turned, the beams where the
      configured mounting points them);
    - ``imu_orientation``: the IMU message carries the true orientation of the
      IMU frame (ENU world, FLU axes, ``orientation_covariance`` 1e-6 rad^2)
      instead of ``orientation_covariance[0] = -1``.
    """

    gyro_unit: str = "rad/s"
    accel_unit: str = "m/s^2"
    pressure_unit: str = "Pa"
    zero_imu_stamps: bool = False
    clock_offsets_s: tuple[tuple[str, float], ...] = ()
    dvl_rotation_rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    state_true_mounting: bool = False
    dvl_head_rotated: bool = False
    imu_orientation: bool = False

    def clock_offset_ns(self, role: str) -> int:
        """How far ``role``'s header stamps run ahead of the other clocks, ns."""
        return sum(round(s * 1e9) for r, s in self.clock_offsets_s if r == role)

    @property
    def dvl_rotated(self) -> bool:
        """Whether the DVL is mounted otherwise than configured."""
        return any(a != 0.0 for a in self.dvl_rotation_rpy_deg)

    def to_json(self) -> dict[str, object]:
        """A JSON-ready dict (for scenario.json)."""
        return {
            "gyro_unit": self.gyro_unit,
            "accel_unit": self.accel_unit,
            "pressure_unit": self.pressure_unit,
            "zero_imu_stamps": self.zero_imu_stamps,
            "clock_offsets_s": {r: s for r, s in self.clock_offsets_s},
            "dvl_rotation_rpy_deg": list(self.dvl_rotation_rpy_deg),
            "state_true_mounting": self.state_true_mounting,
            "dvl_head_rotated": self.dvl_head_rotated,
            "imu_orientation": self.imu_orientation,
        }


#: A recording in the documented conventions.
NO_QUIRKS = Quirks()


def checked_quirks(quirks: Quirks) -> Quirks:
    """``quirks`` if the simulator can write every value; else ScenarioError naming the bad one."""
    from smoother.config.topics import IMU_UNITS
    from smoother.config.units import UNITS, Quantity

    choices = {
        "gyro_unit": IMU_UNITS["gyro_unit"],
        "accel_unit": IMU_UNITS["accel_unit"],
        "pressure_unit": tuple(UNITS[Quantity.PRESSURE]),
    }
    for key, allowed in choices.items():
        value = getattr(quirks, key)
        if value not in allowed:
            raise ScenarioError(f"{key} {value!r}: choose one of {', '.join(allowed)}")
    for role, seconds in quirks.clock_offsets_s:
        if role not in CLOCK_OFFSET_ROLES or not math.isfinite(seconds):
            raise ScenarioError(
                f"clock offset {role}={seconds!r}: give ROLE=SECONDS with ROLE one of "
                f"{', '.join(CLOCK_OFFSET_ROLES)}"
            )
    if len(quirks.dvl_rotation_rpy_deg) != 3 or not all(
        math.isfinite(a) for a in quirks.dvl_rotation_rpy_deg
    ):
        raise ScenarioError(
            f"DVL rotation {quirks.dvl_rotation_rpy_deg!r}: give roll, pitch, yaw in degrees"
        )
    return quirks
