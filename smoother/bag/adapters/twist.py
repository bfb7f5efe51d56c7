"""geometry_msgs/TwistWithCovarianceStamped and TwistStamped published by DVL drivers.

The linear part is the DVL's velocity over ground (m/s) in the DVL frame; the
covariance (row-major 6x6) gives its linear 3x3 block, -1 marking unknown.
These messages carry no validity flag, altitude or beams.
"""

from __future__ import annotations

from smoother.bag.adapters.base import Adapter, FloatArray, Int64Array
from smoother.bag.adapters.dvl import TWIST_LINEAR_COVARIANCE, covariance_from_rows, dvl_samples
from smoother.roles import Role
from smoother.streams import DvlSamples


class TwistWithCovarianceAdapter(Adapter):
    """geometry_msgs/TwistWithCovarianceStamped -> :class:`DvlSamples`."""

    role = Role.DVL
    msgtypes = ("geometry_msgs/msg/TwistWithCovarianceStamped",)
    paths = (
        "twist.twist.linear.x",
        "twist.twist.linear.y",
        "twist.twist.linear.z",
        *(f"twist.covariance[{i}]" for i in TWIST_LINEAR_COVARIANCE),
    )

    def convert(self, t_ns: Int64Array, values: FloatArray) -> DvlSamples:
        """Velocity and covariance in FRD axes."""
        cov = covariance_from_rows(values[:, 3:12])
        return dvl_samples(t_ns, values[:, 0:3], cov, self.spec.convention)


class TwistAdapter(Adapter):
    """geometry_msgs/TwistStamped -> :class:`DvlSamples` (no covariance)."""

    role = Role.DVL
    msgtypes = ("geometry_msgs/msg/TwistStamped",)
    paths = ("twist.linear.x", "twist.linear.y", "twist.linear.z")

    def convert(self, t_ns: Int64Array, values: FloatArray) -> DvlSamples:
        """Velocity in FRD axes."""
        return dvl_samples(t_ns, values[:, 0:3], None, self.spec.convention)
