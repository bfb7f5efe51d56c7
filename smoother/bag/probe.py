"""What a candidate topic's values say about the role auto-detection would give it.

:func:`topic_probe` reads a sample of a topic's messages (every k-th, at most
:data:`SAMPLE_MESSAGES`) and judges it for a role, for
:func:`smoother.bag.suggest.rank`:

- depth, ``sensor_msgs/FluidPressure``: the pressure unit that makes the
  median a mission's depth (:func:`~smoother.bag.adapters.depth.plausible_pressure_unit`),
  and whether the depth changes (a pressure that stays within
  :data:`CONSTANT_DEPTH_M` is a housing or leak sensor, not the vehicle's depth);
- depth, ``std_msgs/Float64``: a median depth in metres that a mission can have;
- IMU: a median ``|linear_acceleration|`` of gravity, in m/s^2 or in g.

Other roles and types get no verdict (None): name and count decide.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from smoother.bag.adapters.base import Conversion
from smoother.bag.adapters.depth import (
    PROPOSED_MEDIAN_DEPTH_M,
    depth_of_pressure,
    plausible_pressure_unit,
)
from smoother.bag.decoders import compile_getter
from smoother.bag.reader import DAMAGE_ERRORS, BagSet, TopicInfo, describe_damage
from smoother.bag.selective import selected_messages
from smoother.bag.suggest import Plausibility, Probe
from smoother.bag.validation import GRAVITY_RATIO_RANGE
from smoother.config.units import UNITS, Quantity
from smoother.errors import BagError
from smoother.roles import Role

FloatArray = NDArray[np.float64]

#: Messages read from a candidate topic at most.
SAMPLE_MESSAGES = 2000
#: A depth spread (5th to 95th percentile, m) below this is a sensor that does not dive.
CONSTANT_DEPTH_M = 0.05

_PRESSURE = "sensor_msgs/msg/FluidPressure"
_FLOAT64 = "std_msgs/msg/Float64"
_IMU = "sensor_msgs/msg/Imu"
_ACCEL = ("linear_acceleration.x", "linear_acceleration.y", "linear_acceleration.z")


def sample_values(bags: BagSet, info: TopicInfo, paths: tuple[str, ...]) -> FloatArray:
    """(N, len(paths)) values of every k-th message of ``info.topic`` (N <= SAMPLE_MESSAGES)."""
    every = max(1, info.count // SAMPLE_MESSAGES)
    get = compile_getter(paths)
    rows: list[tuple[float, ...]] = []
    try:
        messages = selected_messages(bags, bags.connections(info.topic))
        for index, (_, _, raw) in enumerate(messages):
            if index % every == 0:
                rows.append(get(bags.deserialize(raw, info.msgtype)))
    except DAMAGE_ERRORS as err:  # a damaged bag met while sampling a candidate topic
        raise BagError(
            f"{bags.label}: reading topic {info.topic} stopped: {describe_damage(err)}"
        ) from err
    return np.array(rows, dtype=np.float64).reshape(-1, len(paths))


def pressure_plausibility(pressure: FloatArray, conversion: Conversion) -> Plausibility:
    """A FluidPressure topic's published values (any unit) judged as the vehicle's depth."""
    finite = pressure[np.isfinite(pressure)]
    if finite.size == 0:
        return Plausibility(-2.0, "no finite pressure")
    found = plausible_pressure_unit(float(np.median(finite)), conversion)
    if found is None:
        low, high = PROPOSED_MEDIAN_DEPTH_M
        return Plausibility(-2.0, f"no pressure unit gives a depth within {low:g}..{high:g} m")
    unit, median = found
    depth = depth_of_pressure(finite * UNITS[Quantity.PRESSURE][unit], conversion)
    low, high = np.percentile(depth, [5.0, 95.0])
    if high - low < CONSTANT_DEPTH_M:
        return Plausibility(
            -1.0, f"constant at {median:.2f} m in {unit}: a housing or leak sensor?", unit
        )
    return Plausibility(1.0, f"depth {low:.1f}..{high:.1f} m in {unit}", unit)


def topic_probe(bags: BagSet, conversion: Conversion) -> Probe:
    """A :data:`~smoother.bag.suggest.Probe` reading the topics of ``bags``."""

    def probe(role: Role, info: TopicInfo) -> Plausibility | None:
        if role is Role.DEPTH and info.msgtype == _PRESSURE:
            return pressure_plausibility(
                sample_values(bags, info, ("fluid_pressure",))[:, 0], conversion
            )
        if role is Role.DEPTH and info.msgtype == _FLOAT64:
            depth = sample_values(bags, info, ("data",))[:, 0]
            median = float(np.median(depth)) if depth.size else float("nan")
            low, high = PROPOSED_MEDIAN_DEPTH_M
            if low <= median <= high:
                return Plausibility(1.0, f"median depth {median:.1f} m")
            return Plausibility(-2.0, f"median {median:.3g} is not a depth in m")
        if role is Role.IMU and info.msgtype == _IMU:
            norm = np.linalg.norm(sample_values(bags, info, _ACCEL), axis=1)
            median = float(np.median(norm)) if norm.size else float("nan")
            g = conversion.gravity
            low, high = GRAVITY_RATIO_RANGE
            if low * g <= median <= high * g or low <= median <= high:
                return Plausibility(1.0, f"median |f| {median:.3g} is gravity")
            return Plausibility(-2.0, f"median |f| {median:.3g} is not gravity in m/s^2 or g")
        return None

    return probe
