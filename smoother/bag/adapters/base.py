"""What every adapter shares: the conversion constants and the adapter interface.

An adapter knows one message family: which fields to read (dotted paths, see
:mod:`smoother.bag.decoders`), and how to turn those columns into a
:mod:`smoother.streams` record in hydronav conventions (FRD axes, SI units),
reporting what it noticed on the way (e.g. DVL reports its driver marked
invalid).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from smoother.bag.findings import Findings
from smoother.config.limits import Limits
from smoother.config.model import Config, Convention, TopicSpec
from smoother.config.units import Quantity, accepted_units, unit_factor
from smoother.errors import ConfigError
from smoother.roles import Role
from smoother.rotations import R_FLU_FRD

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

#: Standard sea-level pressure, Pa, used when no [sensors.depth] is configured.
STANDARD_ATMOSPHERE_PA = 101325.0


@dataclass(frozen=True)
class Conversion:
    """Constants that turn messages into streams (from a config, or inspection defaults).

    ``water_density`` kg/m^3, ``atmospheric_pressure`` Pa and ``gravity`` m/s^2
    give depth from pressure; ``thruster_count`` (None: unknown) and
    ``thruster_input_range`` (min, max in the vehicle's input unit) check the
    thruster stream; ``nominal_rate_hz`` per role sets the gap threshold;
    ``R_b_imu`` rotates IMU vectors into the body for the upright check,
    ``R_b_mag`` magnetometer vectors for the gyro's unit check; ``limits`` are the
    plausibility limits of the values. ``fin_angle_factors``: per configured fin, the
    factor from its input unit to rad (empty: no fins configured);
    ``magnetic_declination``: magnetic north east of true north (rad; ``None``: not
    configured), for headings that reference magnetic north. ``configured`` says whether
    the values are the user's or defaults.
    """

    water_density: float = 1000.0
    atmospheric_pressure: float = STANDARD_ATMOSPHERE_PA
    gravity: float = 9.81
    thruster_count: int | None = None
    thruster_input_range: tuple[float, float] | None = None
    dvl_beam_count: int = 4
    nominal_rate_hz: Mapping[str, float] = field(default_factory=dict)
    R_b_imu: FloatArray = field(default_factory=lambda: np.eye(3))
    R_b_mag: FloatArray = field(default_factory=lambda: np.eye(3))
    limits: Limits = field(default_factory=Limits)
    fin_angle_factors: tuple[float, ...] = ()
    magnetic_declination: float | None = None
    configured: bool = False

    @classmethod
    def from_config(cls, config: Config) -> Conversion:
        """The constants of ``config`` (vehicle gravity, depth sensor water, thrusters)."""
        sensors = config.sensors
        thrusters = config.vehicle.thrusters
        rates: dict[str, float] = {Role.IMU.value: sensors.imu.rate_hz}
        if sensors.mag is not None:
            rates[Role.MAGNETOMETER.value] = sensors.mag.rate_hz
        if sensors.dvl is not None:
            rates[Role.DVL.value] = sensors.dvl.rate_hz
        if sensors.depth is not None:
            rates[Role.DEPTH.value] = sensors.depth.rate_hz
        if sensors.thrusters is not None:
            rates[Role.THRUSTERS.value] = sensors.thrusters.rate_hz
            rates[Role.FINS.value] = sensors.thrusters.rate_hz
        if sensors.ahrs is not None:
            rates[Role.AHRS.value] = sensors.ahrs.rate_hz
        depth = sensors.depth
        origin = config.origin
        declination = None if origin is None else origin.magnetic_declination_deg
        return cls(
            water_density=depth.water_density if depth else config.vehicle.water_density,
            atmospheric_pressure=depth.atmospheric_pressure if depth else STANDARD_ATMOSPHERE_PA,
            gravity=config.vehicle.gravity,
            thruster_count=len(thrusters),
            thruster_input_range=(
                (min(t.input_min for t in thrusters), max(t.input_max for t in thrusters))
                if thrusters
                else None
            ),
            dvl_beam_count=sensors.dvl.beam_count if sensors.dvl else 4,
            nominal_rate_hz=rates,
            R_b_imu=sensors.imu.mounting.R_b_s,
            R_b_mag=sensors.mag.mounting.R_b_s if sensors.mag else sensors.imu.mounting.R_b_s,
            limits=config.limits,
            fin_angle_factors=tuple(
                unit_factor(Quantity.ANGLE, f.input_unit) or 1.0 for f in config.vehicle.fins
            ),
            magnetic_declination=None if declination is None else math.radians(declination),
            configured=True,
        )


def unit_factor_of(spec: TopicSpec, quantity: Quantity, default: str) -> float:
    """Factor to SI of ``spec.unit`` (``default`` when unset) for ``quantity``."""
    unit = spec.unit or default
    factor = unit_factor(quantity, unit)
    if factor is None:
        raise ConfigError(
            f"[topics.{spec.role}] unit = {unit!r} is not a {quantity.value} unit for "
            f"topic {spec.topic}: use one of {accepted_units(quantity)}"
        )
    return factor


def option_number(spec: TopicSpec, key: str, default: float | None = None) -> float:
    """The numeric option ``key`` of ``spec`` (``default`` when absent)."""
    value = spec.options.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(
            f"[topics.{spec.role}] {key} must be a number for topic {spec.topic}, got {value!r}"
        )
    return float(value)


#: ``R_FLU_FRD`` is diagonal: applying it is a per-axis sign change.
_FLU_FRD_SIGNS = np.diag(R_FLU_FRD)


def to_frd(vectors: FloatArray, convention: Convention) -> FloatArray:
    """(N, 3) sensor-frame vectors in FRD axes: ``x_frd = R_FLU_FRD x_flu`` for FLU data."""
    if convention is Convention.ENU_FLU:
        return np.asarray(vectors * _FLU_FRD_SIGNS, dtype=np.float64)
    return np.array(vectors, dtype=np.float64)


def covariance_to_frd(cov: FloatArray, convention: Convention) -> FloatArray:
    """(N, 3, 3) covariances in FRD axes: ``R cov R^T`` with ``R = R_FLU_FRD`` for FLU data."""
    if convention is Convention.ENU_FLU:
        return np.asarray(cov * np.outer(_FLU_FRD_SIGNS, _FLU_FRD_SIGNS), dtype=np.float64)
    return np.array(cov, dtype=np.float64)


class Adapter(ABC):
    """Reads one message family for one role.

    Subclasses set ``role``, ``msgtypes`` and ``paths`` (the float fields to
    read), optionally ``extra``/``extra_width`` for variable-length parts, and
    implement :meth:`convert`.
    """

    role: ClassVar[Role]
    msgtypes: ClassVar[tuple[str, ...]]
    #: Fields read from every message, in column order.
    paths: tuple[str, ...] = ()
    #: Number of extra columns from :meth:`extra`.
    extra_width: int = 0

    def __init__(self, spec: TopicSpec, conversion: Conversion, findings: Findings) -> None:
        self.spec = spec
        self.conversion = conversion
        self.findings = findings

    def field_paths(self) -> tuple[str, ...]:
        """The fields read from every message, in column order."""
        return self.paths

    def extra(self, msg: Any) -> Sequence[float]:
        """Values from variable-length parts of a deserialised message (``extra_width`` of them)."""
        raise NotImplementedError

    @property
    def uses_extra(self) -> bool:
        """Whether the adapter needs deserialised messages for :meth:`extra`."""
        return self.extra_width > 0

    @abstractmethod
    def convert(self, t_ns: Int64Array, values: FloatArray) -> Any:
        """The stream record for these stamps and columns (hydronav conventions)."""
