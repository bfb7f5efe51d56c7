"""Depth of the pressure sensor, metres, positive down.

- sensor_msgs/FluidPressure (``fluid_pressure``, Pa unless ``unit`` says
  otherwise): ``depth = (p - p_atm) / (rho g)`` with ``rho`` and ``p_atm`` from
  ``[sensors.depth]`` and ``g`` from the vehicle. A median depth that cannot be
  a vehicle's (above the surface, below the deepest ocean) means the unit is
  wrong: the mission fails with the unit that would make sense (one widely used
  simulator publishes kPa in this Pa field).
- std_msgs/Float64 (``data``, header-less: log time) and any message with a
  numeric depth field (``field = "depth"``, ``field = "pose.pose.position.z"``): depth
  in ``unit`` (default m) times ``scale`` (e.g. -1 for an ENU position's z, up).
"""

from __future__ import annotations

import numpy as np

from smoother.bag.adapters.base import (
    Adapter,
    Conversion,
    FloatArray,
    Int64Array,
    option_number,
    unit_factor_of,
)
from smoother.bag.findings import Check, Decision
from smoother.config.units import UNITS, Quantity
from smoother.roles import Role
from smoother.streams import DepthSamples

#: Median depths a whole mission can have, m.
PLAUSIBLE_MEDIAN_DEPTH_M = (-2.0, 11000.0)


def implausible_median_depth(depth: FloatArray) -> float | None:
    """The median of the finite depths (m) when no mission can have it, else None."""
    finite = depth[np.isfinite(depth)]
    if finite.shape[0] == 0:
        return None
    median = float(np.median(finite))
    low, high = PLAUSIBLE_MEDIAN_DEPTH_M
    return None if low <= median <= high else median


def fail_depth(adapter: Adapter, message: str, *, count: int) -> None:
    """Record that the depth topic cannot be right: the mission fails with ``message``."""
    adapter.findings.add(
        Check.IMPLAUSIBLE,
        Decision.FAIL,
        message,
        role=adapter.role.value,
        topic=adapter.spec.topic,
        count=count,
    )


class FluidPressureAdapter(Adapter):
    """sensor_msgs/FluidPressure -> :class:`DepthSamples` via ``(p - p_atm) / (rho g)``."""

    role = Role.DEPTH
    msgtypes = ("sensor_msgs/msg/FluidPressure",)
    paths = ("fluid_pressure",)

    def convert(self, t_ns: Int64Array, values: FloatArray) -> DepthSamples:
        """Depth in metres; fails when the pressure unit cannot be right."""
        factor = unit_factor_of(self.spec, Quantity.PRESSURE, "Pa")
        pressure = values[:, 0]
        depth = self._depth(pressure * factor)
        median = implausible_median_depth(depth)
        if median is not None:
            finite = np.isfinite(depth)
            fail_depth(
                self,
                f"topic {self.spec.topic}: pressure read as {self.spec.unit or 'Pa'} gives a "
                f"median depth of {median:.1f} m: {self._unit_hint(pressure[finite])}",
                count=int(finite.sum()),
            )
        return DepthSamples(t_ns=t_ns, depth=depth)

    def _depth(self, pressure_pa: FloatArray) -> FloatArray:
        return depth_of_pressure(pressure_pa, self.conversion)

    def _unit_hint(self, pressure: FloatArray) -> str:
        found = plausible_pressure_unit(float(np.median(pressure)), self.conversion)
        if found is not None and found[0] != (self.spec.unit or "Pa"):
            unit, depth = found
            return (
                f'set unit = "{unit}" in [topics.depth] (gives {depth:.1f} m), or check '
                "[sensors.depth] atmospheric_pressure"
            )
        return "check the unit in [topics.depth] and [sensors.depth] atmospheric_pressure"


#: Median depths (m) a pressure unit must give to be proposed for a mission.
PROPOSED_MEDIAN_DEPTH_M = (PLAUSIBLE_MEDIAN_DEPTH_M[0], 1000.0)


def depth_of_pressure(pressure_pa: FloatArray, conversion: Conversion) -> FloatArray:
    """``(p - p_atm) / (rho g)``, m, with the constants of ``conversion``."""
    c = conversion
    return (pressure_pa - c.atmospheric_pressure) / (c.water_density * c.gravity)


def plausible_pressure_unit(published: float, conversion: Conversion) -> tuple[str, float] | None:
    """The first pressure unit making the ``published`` median a mission's depth, and the depth.

    Units are tried in the order of :mod:`smoother.config.units` (Pa first); the
    depth (m) must lie in :data:`PROPOSED_MEDIAN_DEPTH_M`.
    """
    low, high = PROPOSED_MEDIAN_DEPTH_M
    for unit, factor in UNITS[Quantity.PRESSURE].items():
        depth = float(depth_of_pressure(np.array([published * factor]), conversion)[0])
        if low <= depth <= high:
            return unit, depth
    return None


class DepthValueAdapter(Adapter):
    """A depth value (positive down) from std_msgs/Float64 or a message's float64 field."""

    role = Role.DEPTH
    msgtypes = ("std_msgs/msg/Float64",)
    paths = ("data",)

    def field_paths(self) -> tuple[str, ...]:
        """``data``, or the configured ``field``."""
        field = self.spec.options.get("field")
        return (field,) if isinstance(field, str) else self.paths

    def convert(self, t_ns: Int64Array, values: FloatArray) -> DepthSamples:
        """Depth in metres; fails when the values cannot be depths."""
        factor = unit_factor_of(self.spec, Quantity.LENGTH, "m")
        depth = values[:, 0] * factor * option_number(self.spec, "scale", 1.0)
        median = implausible_median_depth(depth)
        if median is not None:
            fail_depth(
                self,
                f"topic {self.spec.topic}: median depth {median:.1f} m is not a depth below "
                "the surface: the field must be positive down, in the configured unit",
                count=int(np.isfinite(depth).sum()),
            )
        return DepthSamples(t_ns=t_ns, depth=depth)
