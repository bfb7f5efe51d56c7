"""Physical plausibility limits of the sensor values: the optional ``[limits]`` table.

A value outside its limit cannot have been measured by a working sensor on an
underwater vehicle (a damaged message, a driver bug): ingestion drops the
sample (IMU, magnetometer, depth, thrusters) or flags the DVL report invalid,
and reports the decision (docs/ingestion.md). The defaults are the ranges of
the instruments such vehicles carry; a vehicle with faster dynamics or a wider
sensor range raises them:

```toml
[limits]
angular_rate = { value = 2000, unit = "deg/s" }   # |omega| per axis (gyro range)
specific_force = { value = 16, unit = "m/s^2" }   # |f| per axis
magnetic_field = { value = 1, unit = "mT" }       # |m| per axis (earth + hard iron)
dvl_speed = { value = 10, unit = "m/s" }          # |v| of a DVL report
depth_m = [-5.0, 11000.0]                        # depth range, m (down positive)
thruster_input = 1000.0                           # |u|, the vehicle's input unit
```

Limits apply per axis (``max_i |v_i|``), so an overflow of a sum of squares
never decides; the DVL speed also bounds the norm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from smoother.config.tables import Table
from smoother.config.units import Quantity

#: |omega| per axis, rad/s: 2000 deg/s, the widest range of MEMS and FOG gyros.
ANGULAR_RATE_RAD_S = math.radians(2000.0)
#: |f| per axis, m/s^2: 16 g, the widest accelerometer range in navigation IMUs.
SPECIFIC_FORCE_M_S2 = 16.0 * 9.80665
#: |m| per axis, T: 1 mT, far above the geomagnetic field plus any hard iron.
MAGNETIC_FIELD_T = 1e-3
#: DVL speed, m/s: no vehicle that carries a DVL is faster.
DVL_SPEED_M_S = 10.0
#: Depths a vehicle can have, m: a little above the surface to the deepest ocean.
DEPTH_RANGE_M = (-5.0, 11000.0)
#: Default thruster limit: this many times the largest |input bound| of the vehicle.
THRUSTER_INPUT_FACTOR = 10.0
#: Thruster limit when the vehicle has no thrusters configured (input unit).
THRUSTER_INPUT_FALLBACK = 1e4


@dataclass(frozen=True)
class Limits:
    """Plausibility limits, SI (``thruster_input``: the vehicle's input unit; None: derived
    from the vehicle's input range, :func:`thruster_limit`)."""

    angular_rate: float = ANGULAR_RATE_RAD_S
    specific_force: float = SPECIFIC_FORCE_M_S2
    magnetic_field: float = MAGNETIC_FIELD_T
    dvl_speed: float = DVL_SPEED_M_S
    depth_m: tuple[float, float] = DEPTH_RANGE_M
    thruster_input: float | None = None


def thruster_limit(limits: Limits, input_range: tuple[float, float] | None) -> float:
    """|u| above which a thruster input is implausible: the configured limit, else
    :data:`THRUSTER_INPUT_FACTOR` times the largest |bound| of ``input_range``."""
    if limits.thruster_input is not None:
        return limits.thruster_input
    if input_range is None:
        return THRUSTER_INPUT_FALLBACK
    return THRUSTER_INPUT_FACTOR * max(abs(input_range[0]), abs(input_range[1]), 1.0)


_QUANTITIES = {
    "angular_rate": Quantity.ANGULAR_RATE,
    "specific_force": Quantity.ACCELERATION,
    "magnetic_field": Quantity.MAGNETIC_FIELD,
    "dvl_speed": Quantity.VELOCITY,
}


def parse_limits(root: Table) -> Limits:
    """The ``[limits]`` table of a configuration (defaults where absent)."""
    table = root.optional_table("limits")
    if table is None:
        return Limits()
    defaults = Limits()
    values: dict[str, Any] = {}
    for name, quantity in _QUANTITIES.items():
        value = table.quantity(name, quantity, default=getattr(defaults, name))
        if not value > 0:
            raise table.error(name, f"must be positive, got {value}")
        values[name] = value
    if table.has("depth_m"):
        low, high = table.vector("depth_m", 2, unit="m")
        if not low < high:
            raise table.error("depth_m", f"must be [min, max] with min < max, got {[low, high]}")
        values["depth_m"] = (float(low), float(high))
    if table.has("thruster_input"):
        values["thruster_input"] = table.number("thruster_input", unit="input", positive=True)
    table.finish()
    return Limits(**values)


def limits_to_toml(limits: Limits) -> dict[str, Any]:
    """The ``[limits]`` table that loads back to ``limits`` (empty when all are defaults)."""
    defaults = Limits()
    table: dict[str, Any] = {}
    units = {"angular_rate": "rad/s", "specific_force": "m/s^2", "magnetic_field": "T"}
    for name in _QUANTITIES:
        value = getattr(limits, name)
        if value != getattr(defaults, name):
            table[name] = {"value": value, "unit": units.get(name, "m/s")}
    if limits.depth_m != defaults.depth_m:
        table["depth_m"] = list(limits.depth_m)
    if limits.thruster_input is not None:
        table["thruster_input"] = limits.thruster_input
    return {"limits": table} if table else {}
