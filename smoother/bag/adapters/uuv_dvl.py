"""uuv_sensor_ros_plugins_msgs/DVL: the UUV Simulator's DVL plugin.

``velocity`` (m/s, DVL link frame, ROS FLU axes), ``velocity_covariance``
(row-major 3x3), ``altitude`` (m) and ``beams[i].range`` (m). The message has
no validity flag: lost lock shows as sentinels or zeros, which the input
validation catches.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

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
        self.extra_width = conversion.dvl_beam_count

    def extra(self, msg: Any) -> Sequence[float]:
        """Range of each beam (``dvl_beam_count`` of them), NaN where absent."""
        ranges = [float(b.range) for b in msg.beams[: self.extra_width]]
        return ranges + [float("nan")] * (self.extra_width - len(ranges))

    def convert(self, t_ns: Int64Array, values: FloatArray) -> DvlSamples:
        """Velocity and covariance in FRD axes."""
        return dvl_samples(
            t_ns,
            values[:, 0:3],
            covariance_from_rows(values[:, 3:12]),
            self.spec.convention,
            altitude=values[:, 12],
            beam_ranges=values[:, 13 : 13 + self.extra_width],
        )
