"""dvl_msgs/DVL: Water Linked's ROS 2 driver report (the A50 and A125 DVLs).

``velocity`` (m/s, the DVL's own frame: x forward, y right, z down, so a ``ned-frd``
topic), ``velocity_valid``, ``covariance`` (float64[], the 3x3 velocity covariance
row-major, m^2/s^2; empty or -1 when unknown), ``altitude`` (m, -1 without bottom
lock), ``beams[i].distance`` with ``beams[i].valid`` (kept as the beam ranges, NaN for
an invalid beam), ``fom``, ``status``. The driver's dead reckoning, dvl_msgs/DVLDR, is
an attitude source (:mod:`smoother.bag.adapters.orientation`) and a reference
trajectory (:mod:`smoother.bag.trajectory_topic`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from smoother.bag.adapters.base import Adapter, FloatArray, Int64Array
from smoother.bag.adapters.dvl import covariance_from_rows, dvl_samples, flag_invalid
from smoother.roles import Role
from smoother.streams import DvlSamples

DVL_MSGS_BEAMS = 4


class DvlMsgsAdapter(Adapter):
    """dvl_msgs/DVL -> :class:`DvlSamples` with covariance, altitude and beam distances."""

    role = Role.DVL
    msgtypes = ("dvl_msgs/msg/DVL",)
    paths = ("velocity.x", "velocity.y", "velocity.z", "altitude", "velocity_valid")
    extra_width = 9 + DVL_MSGS_BEAMS

    def extra(self, msg: Any) -> Sequence[float]:
        """The covariance (9 values, NaN when not given) and the four beam distances."""
        cov = [float(c) for c in msg.covariance]
        covariance = cov if len(cov) == 9 else [float("nan")] * 9
        ranges = [
            float(b.distance) if b.valid else float("nan") for b in msg.beams[:DVL_MSGS_BEAMS]
        ]
        return covariance + ranges + [float("nan")] * (DVL_MSGS_BEAMS - len(ranges))

    def convert(self, t_ns: Int64Array, values: FloatArray) -> DvlSamples:
        """Velocity and covariance in FRD axes; reports the driver marks invalid are flagged."""
        valid = values[:, 4] != 0.0
        flag_invalid(self, t_ns, valid)
        cov = covariance_from_rows(np.nan_to_num(values[:, 5:14], nan=-1.0))
        return dvl_samples(
            t_ns,
            values[:, 0:3],
            cov,
            self.spec.convention,
            valid=valid,
            altitude=values[:, 3],
            beam_ranges=values[:, 14 : 14 + DVL_MSGS_BEAMS],
        )
