"""uuv_sensor_ros_plugins_msgs/DVL: the UUV Simulator's DVL plugin.

``velocity`` (m/s, DVL link frame, ROS FLU axes), ``velocity_covariance``
(row-major 3x3), ``altitude`` (m) and ``beams[i].range`` (m). The message has
no validity flag: lost lock shows as sentinels or zeros, which the input
validation catches.

Each beam's ``pose`` is its ray sensor's link in the DVL link's frame; a Gazebo ray
casts along its link's +x axis, so the beam's direction in the DVL frame is
``R(q) [1, 0, 0]``. The plugin (uuv_simulator's DVLROSPlugin) writes the orientation as
the rotation's unit axis in ``x, y, z`` and ``cos(angle / 2)`` in ``w``, not as a unit
quaternion: a (x, y, z, w) of norm above one whose vector part is a unit vector is read
that way, a unit quaternion as one.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from smoother.bag.adapters.base import Adapter, Conversion, FloatArray, Int64Array
from smoother.bag.adapters.dvl import covariance_from_rows, dvl_samples
from smoother.bag.findings import Findings
from smoother.config.model import TopicSpec
from smoother.roles import Role
from smoother.streams import DvlSamples


class UuvDvlAdapter(Adapter):
    """uuv_sensor_ros_plugins_msgs/DVL -> :class:`DvlSamples` with beam ranges."""

    role = Role.DVL
    msgtypes = ("uuv_sensor_ros_plugins_msgs/msg/DVL",)
    paths = (
        "velocity.x",
        "velocity.y",
        "velocity.z",
        *(f"velocity_covariance[{i}]" for i in range(9)),
        "altitude",
    )

    def __init__(self, spec: TopicSpec, conversion: Conversion, findings: Findings) -> None:
        super().__init__(spec, conversion, findings)
        self.beams = conversion.dvl_beam_count
        self.extra_width = 4 * self.beams

    def extra(self, msg: Any) -> Sequence[float]:
        """Range of each beam (``dvl_beam_count`` of them), then each beam's direction
        (x, y, z in the DVL link frame); NaN where absent."""
        beams = msg.beams[: self.beams]
        missing = self.beams - len(beams)
        ranges = [float(b.range) for b in beams] + [float("nan")] * missing
        directions = [float(c) for b in beams for c in beam_direction(b.pose.pose.orientation)]
        return ranges + directions + [float("nan")] * (3 * missing)

    def convert(self, t_ns: Int64Array, values: FloatArray) -> DvlSamples:
        """Velocity and covariance in FRD axes, beam ranges and directions."""
        first = 13 + self.beams
        return dvl_samples(
            t_ns,
            values[:, 0:3],
            covariance_from_rows(values[:, 3:12]),
            self.spec.convention,
            altitude=values[:, 12],
            beam_ranges=values[:, 13:first],
            beam_unit=values[:, first : first + 3 * self.beams].reshape(-1, self.beams, 3),
        )


#: A quaternion's norm within this of one is read as a unit quaternion.
_UNIT_TOLERANCE = 1e-3


def beam_direction(orientation: Any) -> tuple[float, float, float]:
    """The +x axis of a beam link's orientation (see the module docstring), or NaNs.

    A unit quaternion ``q`` gives ``R(q) e_x``; the plugin's ``(axis, cos(angle / 2))``
    gives the same through ``q = (w, sin(angle / 2) axis)``. ``R(q) e_x = (1 - 2 (y^2 +
    z^2), 2 (x y + w z), 2 (x z - w y))``."""
    x, y, z, w = (
        float(orientation.x),
        float(orientation.y),
        float(orientation.z),
        float(orientation.w),
    )
    vector = float(np.sqrt(x * x + y * y + z * z))
    if abs(x * x + y * y + z * z + w * w - 1.0) > _UNIT_TOLERANCE:
        if abs(vector - 1.0) > _UNIT_TOLERANCE or abs(w) > 1.0:
            return (float("nan"),) * 3
        half_sine = float(np.sqrt(max(0.0, 1.0 - w * w)))
        x, y, z = x * half_sine, y * half_sine, z * half_sine
    return (
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y + w * z),
        2.0 * (x * z - w * y),
    )
