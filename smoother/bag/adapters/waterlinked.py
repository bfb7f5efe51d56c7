"""waterlinked_a50_ros_driver/DVL: the Water Linked A50 driver's report.

``velocity`` (m/s, the A50's own frame: x forward, y right, z down, so a
``ned-frd`` topic), ``altitude`` (m, -1 without bottom lock),
``velocity_valid`` (the driver's lock flag), ``beams[i].distance`` (m) with
``beams[i].valid``. The message has no covariance (the JSON topic does).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from smoother.bag.adapters.base import Adapter, FloatArray, Int64Array
from smoother.bag.adapters.dvl import dvl_samples, flag_invalid
from smoother.roles import Role
from smoother.streams import DvlSamples

A50_BEAMS = 4


class WaterLinkedA50Adapter(Adapter):
    """waterlinked_a50_ros_driver/DVL -> :class:`DvlSamples` with beam distances."""

    role = Role.DVL
    msgtypes = ("waterlinked_a50_ros_driver/msg/DVL",)
    paths = ("velocity.x", "velocity.y", "velocity.z", "altitude", "velocity_valid")
    extra_width = A50_BEAMS

    def extra(self, msg: Any) -> Sequence[float]:
        """Distance of each of the four beams, NaN where the beam is not valid or absent."""
        ranges = [float(b.distance) if b.valid else float("nan") for b in msg.beams[:A50_BEAMS]]
        return ranges + [float("nan")] * (A50_BEAMS - len(ranges))

    def convert(self, t_ns: Int64Array, values: FloatArray) -> DvlSamples:
        """Velocity in FRD axes; reports the driver marks invalid are flagged."""
        valid = values[:, 4] != 0.0
        flag_invalid(self, t_ns, valid)
        return dvl_samples(
            t_ns,
            values[:, 0:3],
            None,
            self.spec.convention,
            valid=valid,
            altitude=values[:, 3],
            beam_ranges=values[:, 5 : 5 + A50_BEAMS],
        )
