"""Choices of a simulation run that the command line offers (no heavy imports here)."""

from __future__ import annotations

from enum import Enum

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
