"""marine_acoustic_msgs/Dvl: the vendor-neutral DVL report (header stamp = time of validity).

``velocity`` (m/s, instrument frame), ``velocity_covar`` (row-major 3x3, -1
unknown), ``altitude`` (m), ``velocity_mode`` (1 bottom track, 2 water track),
``beam_velocities_valid``, ``beam_ranges_valid``, ``range[4]`` (m) and
``beam_unit_vec[4]`` (each beam's direction in the instrument frame). A
report is valid when its beam velocities are and it tracks the bottom:
water-track velocity is relative to the water, not the ground.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from smoother.bag.adapters.base import Adapter, FloatArray, Int64Array
from smoother.bag.adapters.dvl import covariance_from_rows, dvl_samples
from smoother.bag.findings import Check, Decision
from smoother.roles import Role
from smoother.streams import DvlSamples

DVL_MODE_BOTTOM = 1
BEAMS = 4


class MarineAcousticDvlAdapter(Adapter):
    """marine_acoustic_msgs/Dvl -> :class:`DvlSamples` with beam ranges."""

    role = Role.DVL
    msgtypes = ("marine_acoustic_msgs/msg/Dvl",)
    paths = (
        "velocity.x",
        "velocity.y",
        "velocity.z",
        *(f"velocity_covar[{i}]" for i in range(9)),
        "altitude",
        "velocity_mode",
        "beam_velocities_valid",
        "beam_ranges_valid",
        *(f"range[{i}]" for i in range(BEAMS)),
    )

    extra_width = 3 * BEAMS

    def extra(self, msg: Any) -> Sequence[float]:
        """The four beam unit vectors, x, y, z of each in turn."""
        return [float(c) for v in msg.beam_unit_vec[:BEAMS] for c in (v.x, v.y, v.z)]

    def convert(self, t_ns: Int64Array, values: FloatArray) -> DvlSamples:
        """Velocity and covariance in FRD axes; invalid and water-track reports flagged."""
        velocities_valid = values[:, 14] != 0.0
        bottom = values[:, 13] == DVL_MODE_BOTTOM
        for mask, check, what in (
            (~velocities_valid, Check.DVL_INVALID_FLAG, "have beam_velocities_valid = false"),
            (
                velocities_valid & ~bottom,
                Check.DVL_WATER_TRACK,
                "are water-track (velocity_mode != 1)",
            ),
        ):
            count = int(mask.sum())
            if count:
                self.findings.add(
                    check,
                    Decision.FLAG,
                    f"topic {self.spec.topic}: {count} of {len(mask)} reports {what}: "
                    "kept with valid = False, never fused",
                    role=self.role.value,
                    topic=self.spec.topic,
                    count=count,
                    t_ns=int(t_ns[mask][0]),
                )
        ranges_valid = values[:, 15] != 0.0
        ranges = np.where(ranges_valid[:, None], values[:, 16 : 16 + BEAMS], np.nan)
        return dvl_samples(
            t_ns,
            values[:, 0:3],
            covariance_from_rows(values[:, 3:12]),
            self.spec.convention,
            valid=velocities_valid & bottom,
            altitude=values[:, 12],
            beam_ranges=ranges,
            beam_unit=values[:, 16 + BEAMS : 16 + 4 * BEAMS].reshape(-1, BEAMS, 3),
        )
