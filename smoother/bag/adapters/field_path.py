"""Values read by field path from any message type: thrusters, fins, a heading, a DVL.

``field = "..."`` or ``fields = [...]`` in ``[topics.ROLE]`` (:mod:`smoother.config.topics`)
names numeric fields of the topic's message type (the bag's own definition, checked
when the topic is planned: :mod:`smoother.bag.field_paths`), e.g. a torpedo AUV's
controller message ``header; float64[4] fin; int64 thruster``:

- thrusters: ``field = "thruster"`` (one thruster) or ``fields = [...]`` (one per
  thruster, in the vehicle's order), times ``input_scale``;
- fins: ``fields = ["fin[0]", ...]`` (one per ``[[vehicle.fins]]`` entry, in that
  order), in each fin's ``input_unit``, times ``scale``; also a
  ``std_msgs/Float64MultiArray`` with ``channels`` (:class:`FinArrayAdapter`);
- ahrs: ``field = "heading"``: a heading
  (:func:`~smoother.bag.adapters.orientation.heading_samples`);
- dvl: ``fields = [x, y, z]``: the velocity in the DVL frame (the topic's convention),
  times ``scale``, with an optional boolean ``valid_field``;
- depth: ``field`` with :class:`~smoother.bag.adapters.depth.DepthValueAdapter`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from smoother.bag.adapters.base import Adapter, FloatArray, Int64Array, option_number
from smoother.bag.adapters.dvl import dvl_samples, flag_invalid
from smoother.bag.adapters.orientation import heading_samples
from smoother.bag.adapters.thrusters import ArrayThrusterAdapter, input_scale
from smoother.bag.findings import Check, Decision
from smoother.config.model import TopicSpec
from smoother.roles import Role
from smoother.streams import AttitudeSamples, DvlSamples, FinAngles, ThrusterInputs


def configured_paths(spec: TopicSpec) -> list[str]:
    """The value paths of ``spec`` (``field`` or ``fields``), without ``valid_field``."""
    if "fields" in spec.options:
        value = spec.options["fields"]
        return [str(v) for v in value] if isinstance(value, list | tuple) else []
    field = spec.options.get("field")
    return [field] if isinstance(field, str) else []


def uses_field_paths(spec: TopicSpec) -> bool:
    """Whether ``spec`` reads its values by field path."""
    return "field" in spec.options or "fields" in spec.options


class FieldPathAdapter(Adapter):
    """Base of the adapters that read configured field paths of any message type."""

    msgtypes = ()

    def field_paths(self) -> tuple[str, ...]:
        """The configured paths (and ``valid_field`` last, when given)."""
        valid = self.spec.options.get("valid_field")
        return tuple(configured_paths(self.spec)) + ((valid,) if isinstance(valid, str) else ())

    def check_count(self, expected: int | None, noun: str) -> bool:
        """Whether the paths give one value per actuator (a ``fail`` finding otherwise)."""
        count = len(configured_paths(self.spec))
        if expected is None or count == expected:
            return True
        self.findings.add(
            Check.THRUSTER_COUNT,
            Decision.FAIL,
            f"[topics.{self.role.value}] reads {count} fields but the vehicle has {expected} "
            f"{noun}s: give one field per {noun}, in the vehicle's order",
            role=self.role.value,
            topic=self.spec.topic,
        )
        return False

    def convert(self, t_ns: Int64Array, values: FloatArray) -> Any:
        """The role's stream (subclasses)."""
        raise NotImplementedError


class ThrusterFieldAdapter(FieldPathAdapter):
    """Thruster inputs from field paths, times ``input_scale``."""

    role = Role.THRUSTERS

    def convert(self, t_ns: Int64Array, values: FloatArray) -> ThrusterInputs:
        """One column per thruster."""
        self.check_count(self.conversion.thruster_count, "thruster")
        return ThrusterInputs(t_ns=t_ns, u=values * input_scale(self.spec))


def fin_angles(adapter: Adapter, t_ns: Int64Array, values: FloatArray) -> FinAngles:
    """Fin deflections (rad) of raw values in each fin's input unit, times ``scale``."""
    factors = np.asarray(adapter.conversion.fin_angle_factors, dtype=np.float64)
    if factors.shape[0] != values.shape[1]:
        factors = np.ones(values.shape[1])
    scale = option_number(adapter.spec, "scale", 1.0)
    return FinAngles(t_ns=t_ns, angle=values * (scale * factors))


def _fin_count(adapter: Adapter) -> int | None:
    count = len(adapter.conversion.fin_angle_factors)
    return count if adapter.conversion.configured else None


class FinFieldAdapter(FieldPathAdapter):
    """Fin deflections from field paths (:func:`fin_angles`)."""

    role = Role.FINS

    def convert(self, t_ns: Int64Array, values: FloatArray) -> FinAngles:
        """One column per fin, rad."""
        self.check_count(_fin_count(self), "fin")
        return fin_angles(self, t_ns, values)


class FinArrayAdapter(ArrayThrusterAdapter):
    """std_msgs/Float64MultiArray (header-less: log time) of fin deflections, ``channels``."""

    role = Role.FINS
    msgtypes = ("std_msgs/msg/Float64MultiArray",)

    def expected_count(self) -> int | None:
        """One value per configured fin."""
        return _fin_count(self)

    def array_of(self, msg: Any) -> Sequence[float]:
        """``data``."""
        data: Sequence[float] = msg.data
        return data

    def convert(self, t_ns: Int64Array, values: FloatArray) -> FinAngles:
        """The selected values as fin deflections (rad)."""
        t, raw = self.select(t_ns, values)
        return fin_angles(self, t, raw)


class HeadingFieldAdapter(FieldPathAdapter):
    """A heading value from a field path (``unit``, ``direction``, ``scale``)."""

    role = Role.AHRS

    def convert(self, t_ns: Int64Array, values: FloatArray) -> AttitudeSamples:
        """Heading-only samples."""
        return heading_samples(self, t_ns, values[:, 0])


class DvlFieldAdapter(FieldPathAdapter):
    """A DVL velocity from three field paths (times ``scale``) and an optional validity flag."""

    role = Role.DVL

    def convert(self, t_ns: Int64Array, values: FloatArray) -> DvlSamples:
        """Velocity in FRD axes; reports whose ``valid_field`` is false are flagged."""
        valid = values[:, 3] != 0.0 if values.shape[1] > 3 else None
        if valid is not None:
            flag_invalid(self, t_ns, valid, str(self.spec.options.get("valid_field")))
        scale = option_number(self.spec, "scale", 1.0)
        return dvl_samples(t_ns, values[:, 0:3] * scale, None, self.spec.convention, valid=valid)


#: The field-path adapter of each role that reads values by path (depth: its own).
FIELD_PATH_ADAPTERS: dict[Role, type[FieldPathAdapter]] = {
    Role.THRUSTERS: ThrusterFieldAdapter,
    Role.FINS: FinFieldAdapter,
    Role.AHRS: HeadingFieldAdapter,
    Role.DVL: DvlFieldAdapter,
}
