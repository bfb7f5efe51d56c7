"""Units accepted in configuration files and their factors to SI.

A noise value in a config is a table that says what it is and in which unit,
``{ density = 0.01, unit = "deg/s/sqrt(Hz)" }`` or
``{ sigma = 50, unit = "nT" }``: continuous-time densities and per-sample
sigmas are never confused (sigma = density * sqrt(rate)).
"""

from __future__ import annotations

import math
from enum import Enum

_DEG = math.pi / 180.0
_G0 = 9.80665


class Quantity(Enum):
    """Physical quantities a configuration value may carry."""

    ANGULAR_RATE = "angular rate"
    ANGULAR_RATE_DENSITY = "angular rate noise density"
    ANGULAR_RATE_RANDOM_WALK = "angular rate random walk"
    ACCELERATION = "acceleration"
    ACCELERATION_DENSITY = "acceleration noise density"
    ACCELERATION_RANDOM_WALK = "acceleration random walk"
    MAGNETIC_FIELD = "magnetic field"
    VELOCITY = "velocity"
    PRESSURE = "pressure"
    LENGTH = "length"
    ANGLE = "angle"


#: unit string -> factor to SI, per quantity.
UNITS: dict[Quantity, dict[str, float]] = {
    Quantity.ANGULAR_RATE: {"rad/s": 1.0, "deg/s": _DEG, "deg/h": _DEG / 3600.0},
    Quantity.ANGULAR_RATE_DENSITY: {
        "rad/s/sqrt(Hz)": 1.0,
        "deg/s/sqrt(Hz)": _DEG,
        "deg/h/sqrt(Hz)": _DEG / 3600.0,
        "deg/sqrt(h)": _DEG / 60.0,
        "rad/sqrt(s)": 1.0,
    },
    Quantity.ANGULAR_RATE_RANDOM_WALK: {
        "rad/s^2/sqrt(Hz)": 1.0,
        "rad/s/sqrt(s)": 1.0,
        "deg/s/sqrt(s)": _DEG,
        "deg/h/sqrt(h)": _DEG / 3600.0 / 60.0,
    },
    Quantity.ACCELERATION: {"m/s^2": 1.0, "g": _G0, "mg": 1e-3 * _G0, "ug": 1e-6 * _G0},
    Quantity.ACCELERATION_DENSITY: {
        "m/s^2/sqrt(Hz)": 1.0,
        "m/s/sqrt(s)": 1.0,
        "ug/sqrt(Hz)": 1e-6 * _G0,
        "mg/sqrt(Hz)": 1e-3 * _G0,
    },
    Quantity.ACCELERATION_RANDOM_WALK: {
        "m/s^3/sqrt(Hz)": 1.0,
        "m/s^2/sqrt(s)": 1.0,
        "ug/sqrt(s)": 1e-6 * _G0,
    },
    Quantity.MAGNETIC_FIELD: {"T": 1.0, "mT": 1e-3, "uT": 1e-6, "nT": 1e-9, "G": 1e-4, "mG": 1e-7},
    Quantity.VELOCITY: {"m/s": 1.0, "mm/s": 1e-3, "cm/s": 1e-2},
    Quantity.PRESSURE: {"Pa": 1.0, "hPa": 100.0, "kPa": 1e3, "mbar": 100.0, "bar": 1e5},
    Quantity.LENGTH: {"m": 1.0, "cm": 1e-2, "mm": 1e-3},
    Quantity.ANGLE: {"rad": 1.0, "deg": _DEG},
}


def unit_factor(quantity: Quantity, unit: str) -> float | None:
    """Factor from ``unit`` to SI for ``quantity``, or None if the unit is not accepted."""
    return UNITS[quantity].get(unit.strip())


def accepted_units(quantity: Quantity) -> str:
    """The accepted unit strings for ``quantity``, for error messages."""
    return ", ".join(f'"{u}"' for u in UNITS[quantity])
