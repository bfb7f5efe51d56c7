"""``[[vehicle.fins]]``: control surfaces of a fin-steered vehicle (a torpedo AUV).

Each entry is one fin (a rudder, a stern plane) with keys

- ``name``; ``position_b`` (m): the fin's centre of pressure in the body frame;
- ``axis_b``: unit vector of the fin's stock, perpendicular to the body x axis (a
  rudder ``[0, 0, 1]``, a stern plane ``[0, 1, 0]``); a positive deflection turns the
  fin about it (right hand);
- the lift, either ``lift_coefficient`` (N per (m/s)^2 per rad) or ``area`` (m^2)
  with ``lift_slope`` (``C_L_alpha``, 1/rad, default 3.12, Prestero's value for the
  REMUS fins): ``c_L = rho A C_L_alpha / 2`` with the vehicle's water density;
- ``drag_coefficient`` (N per (m/s)^2 per rad^2, default 0), the drag growing with
  the square of the deflection;
- ``input_unit`` (``"deg"``, default, or ``"rad"``): the unit of the recorded fin
  inputs; ``input_range = [min, max]`` in that unit (the deflection limits).

The force model (lift and drag proportional to the square of the through-water
speed and to the fin's angle of attack) is :mod:`smoother.fins`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from smoother.config.model import Fin
from smoother.config.tables import Table
from smoother.config.units import Quantity, unit_factor

#: Lift slope of a low-aspect-ratio fin (1/rad): Prestero's REMUS fins.
DEFAULT_LIFT_SLOPE = 3.12
#: Input units of the fin deflections.
FIN_INPUT_UNITS = ("deg", "rad")
_UNIT_TOLERANCE = 1e-6


def parse_fins(vehicle: Table, water_density: float) -> tuple[Fin, ...]:
    """The ``[[vehicle.fins]]`` entries (none when the key is absent)."""
    if not vehicle.has("fins"):
        vehicle.raw("fins", None)
        return ()
    fins = tuple(_fin(entry, water_density) for entry in vehicle.tables("fins"))
    names = [f.name for f in fins]
    if len(set(names)) != len(names):
        raise vehicle.error("fins", f"fin names must be unique, got {names}")
    return fins


def _fin(t: Table, water_density: float) -> Fin:
    axis = t.vector("axis_b", 3, unit="unit vector")
    norm = float(np.linalg.norm(axis))
    if abs(norm - 1.0) > _UNIT_TOLERANCE:
        raise t.error("axis_b", f"has norm {norm:.6g}: give a unit vector")
    if abs(axis[0]) > 1e-3:
        raise t.error(
            "axis_b",
            f"{axis.tolist()} is not perpendicular to the body x axis: a fin turns about an "
            "axis across the flow (a rudder [0, 0, 1], a stern plane [0, 1, 0])",
        )
    if t.has("lift_coefficient"):
        if t.has("area") or t.has("lift_slope"):
            raise t.error("lift_coefficient", "give either lift_coefficient or area, not both")
        lift = t.number("lift_coefficient", unit="N s^2/m^2 per rad", nonnegative=True)
    else:
        if not t.has("area"):
            raise t.error("area", "missing: give area (m^2) or lift_coefficient")
        area = t.number("area", unit="m^2", positive=True)
        slope = t.number("lift_slope", unit="1/rad", positive=True, default=DEFAULT_LIFT_SLOPE)
        lift = 0.5 * water_density * area * slope
    unit = t.choice("input_unit", FIN_INPUT_UNITS, default="deg")
    factor = unit_factor(Quantity.ANGLE, unit) or 1.0
    limits = t.vector("input_range", 2, unit=unit)
    if not limits[0] < 0.0 < limits[1]:
        raise t.error("input_range", f"must be [min, max] with min < 0 < max, got {limits}")
    if max(abs(limits)) * factor > math.radians(60.0):
        raise t.error("input_range", f"{limits} {unit} is beyond 60 deg: check input_unit")
    fin = Fin(
        name=t.string("name"),
        position_b=t.vector("position_b", 3, unit="m"),
        axis_b=axis,
        lift_coefficient=lift,
        drag_coefficient=t.number(
            "drag_coefficient", unit="N s^2/m^2 per rad^2", nonnegative=True, default=0.0
        ),
        angle_min=float(limits[0] * factor),
        angle_max=float(limits[1] * factor),
        input_unit=unit,
    )
    t.finish()
    return fin


def fins_to_toml(fins: tuple[Fin, ...]) -> list[dict[str, Any]]:
    """The ``[[vehicle.fins]]`` entries that :func:`parse_fins` reads back to ``fins``."""
    entries = []
    for fin in fins:
        factor = unit_factor(Quantity.ANGLE, fin.input_unit) or 1.0
        entries.append(
            {
                "name": fin.name,
                "position_b": fin.position_b.tolist(),
                "axis_b": fin.axis_b.tolist(),
                "lift_coefficient": fin.lift_coefficient,
                "drag_coefficient": fin.drag_coefficient,
                "input_unit": fin.input_unit,
                "input_range": [fin.angle_min / factor, fin.angle_max / factor],
            }
        )
    return entries
