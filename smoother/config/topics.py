"""The ``[topics]`` section: which bag topic feeds each sensor role, and how to read it.

Each role (``imu``, ``magnetometer``, ``dvl``, ``depth``, ``thrusters``, ``ahrs``,
``fins``) is a table; only ``imu`` is required. Keys (docs/ingestion.md has the full schema):

- ``topic``: the topic name (``thrusters`` may give ``topics = [...]`` instead:
  one ``FloatStamped`` topic per thruster, in the vehicle's thruster order).
- ``type``: the expected message type (``pkg/msg/Name`` or ``pkg/Name``),
  checked against the bag when given; otherwise the bag's type picks the adapter.
- ``convention``: ``"enu-flu"`` (REP-103, the default) or ``"ned-frd"``: the axes
  the topic's vectors are given in; FLU vectors are turned into FRD at ingestion.
- ``unit``: magnetometer ``T``/``mT``/``uT``/``nT``/``G``/``mG`` (default ``T``);
  depth: a pressure unit (``Pa``, ``hPa``, ``kPa``, ``mbar``, ``bar``) for
  pressure messages, a length unit (``m``, ``cm``, ``mm``) for depth messages.
- imu only: ``gyro_unit`` (``rad/s`` default, ``deg/s``) and ``accel_unit``
  (``m/s^2`` default, ``g``): the units the driver publishes the angular rate
  and the specific force in; converted to SI at ingestion.
- ``time_offset_s``: added to every stamp of the topic (measurement time =
  stamp + offset), seconds.
- ``stamp``: ``"header"`` (default for stamped messages) or ``"log"`` (the bag's
  receive time; the only choice for header-less messages).
- values by field path (:data:`smoother.roles.FIELD_PATH_ROLES`): ``field = "..."``
  (depth, a heading, a single thruster or fin) or ``fields = [...]`` (one per
  thruster or fin; the DVL's three velocity components, with an optional boolean
  ``valid_field``) names numeric fields of any message type the bag defines, e.g.
  ``"depth"``, ``"pose.pose.position.z"``, ``"fin[0]"``; ``scale`` multiplies them
  (thrusters: ``input_scale``).
- ``north`` (imu, ahrs): ``"true"`` (default) or ``"magnetic"`` (then ``[origin]
  magnetic_declination_deg`` turns it into true north): the north of an orientation
  or heading; ahrs heading values also take ``unit`` (``rad`` default, ``deg``) and
  ``direction`` (``clockwise-from-north``, the default compass heading, or
  ``counterclockwise-from-east``, an ENU yaw).
- thrusters only: ``channels`` (indices into the message's array, one per
  thruster), ``input_scale`` (multiplies the values, e.g. 100 for [-1, 1] inputs
  and a vehicle in percent), and for ``mavros_msgs/RCOut`` ``pwm_neutral_us``
  (default 1500) and ``pwm_per_unit_input`` (microseconds per input unit):
  ``u = (pwm - pwm_neutral_us) / pwm_per_unit_input``.

Adapter settings are kept in :attr:`TopicSpec.options` under their TOML key, so
:func:`topics_to_toml` writes back exactly what :func:`parse_topics` read.
"""

from __future__ import annotations

import difflib
import math
import re
from typing import Any

from smoother.config.model import Convention, TopicSpec
from smoother.config.tables import Table
from smoother.config.units import Quantity, accepted_units, unit_factor
from smoother.errors import ConfigError
from smoother.roles import FIELD_PATH_ROLES, MESSAGE_TYPES, Role, Stamp

_COMMON_KEYS = ("topic", "type", "convention", "time_offset_s", "stamp")
_ROLE_KEYS: dict[Role, tuple[str, ...]] = {
    Role.IMU: ("gyro_unit", "accel_unit", "north"),
    Role.MAGNETOMETER: ("unit",),
    Role.DVL: ("fields", "valid_field", "scale"),
    Role.DEPTH: ("unit", "field", "scale"),
    Role.THRUSTERS: (
        "topics",
        "channels",
        "input_scale",
        "pwm_neutral_us",
        "pwm_per_unit_input",
        "field",
        "fields",
    ),
    Role.AHRS: ("north", "unit", "direction", "field", "scale"),
    Role.FINS: ("channels", "field", "fields", "scale"),
}
_TYPE_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*/(msg/)?[A-Za-z][A-Za-z0-9_]*$")
_SEGMENT = r"[A-Za-z_][A-Za-z0-9_]*(\[\d+\])?"
_FIELD_RE = re.compile(rf"^{_SEGMENT}(\.{_SEGMENT})*$")
#: Which north an orientation or heading topic references (``north`` key).
NORTHS = ("true", "magnetic")
#: How a heading scalar counts (``direction`` key): a compass heading, or an ENU yaw.
HEADING_DIRECTIONS = ("clockwise-from-north", "counterclockwise-from-east")
#: Units of a heading scalar.
HEADING_UNITS = ("rad", "deg")


def normalise_msgtype(msgtype: str) -> str:
    """``pkg/Name`` -> ``pkg/msg/Name`` (the spelling rosbags uses for ROS 1 and ROS 2)."""
    package, *rest = msgtype.split("/")
    return f"{package}/msg/{rest[-1]}"


def parse_topics(
    table: dict[str, Any], source: str, *, required: Role = Role.IMU
) -> dict[str, TopicSpec]:
    """Validate the ``[topics]`` section of ``source`` into one :class:`TopicSpec` per role.

    Raises :class:`ConfigError` (one line: ``FILE: topics.ROLE.KEY: PROBLEM``) for
    an unknown role or key, a wrong value, or a missing ``required`` role (the IMU: every
    mission needs it; a magnetometer calibration needs only the magnetometer).
    """
    if not isinstance(table, dict):
        raise ConfigError(f"{source}: topics: must be a table of roles ([topics.imu], ...)")
    root = Table(table, "topics", source)
    roles = [r.value for r in Role]
    for name in table:
        if name not in roles:
            close = difflib.get_close_matches(name, roles, n=1)
            hint = f'did you mean "{close[0]}"?' if close else f"use one of {', '.join(roles)}"
            raise root.error(name, f"is not a role: {hint}")
    if required.value not in table:
        need = "every mission needs" if required is Role.IMU else "this needs"
        raise root.error(required.value, f"missing: {need} [topics.{required.value}] (topic = ...)")
    return {
        role.value: _parse_role(role, table[role.value], root)
        for role in Role
        if role.value in table
    }


def _parse_role(role: Role, data: Any, root: Table) -> TopicSpec:
    t = root.subtable_of(role.value, data)
    allowed = _COMMON_KEYS + _ROLE_KEYS[role]
    for key in data:
        if key not in allowed:
            close = difflib.get_close_matches(key, allowed, n=1)
            hint = f'did you mean "{close[0]}"?' if close else f"use {', '.join(allowed)}"
            raise t.error(key, f"is not a key of [topics.{role.value}]: {hint}")
    options: dict[str, object] = {}
    topic = _topic(role, t, options)
    msgtype = _msgtype(role, t)
    convention = Convention(
        t.choice("convention", tuple(c.value for c in Convention), default="enu-flu")
    )
    unit = _unit(role, t)
    offset_s = t.number("time_offset_s", unit="s", default=0.0)
    if t.has("stamp"):
        options["stamp"] = t.choice("stamp", tuple(s.value for s in Stamp))
    if role is Role.IMU:
        for key, quantity in IMU_UNIT_KEYS.items():
            if t.has(key):
                options[key] = _imu_unit(t, key, quantity)
    _field_options(role, t, options)
    if t.has("north"):
        options["north"] = t.choice("north", NORTHS)
    if role is Role.AHRS:
        _heading_options(t, msgtype, options)
    if role in (Role.THRUSTERS, Role.FINS):
        _thruster_options(t, msgtype, options)
    t.finish()
    return TopicSpec(
        role=role.value,
        topic=topic,
        msgtype=msgtype,
        convention=convention,
        unit=unit,
        time_offset_ns=round(offset_s * 1e9),
        options=options,
    )


def _topic(role: Role, t: Table, options: dict[str, object]) -> str:
    if role is Role.THRUSTERS and t.has("topics"):
        if t.has("topic"):
            raise t.error("topics", 'give either topic = "..." or topics = [...], not both')
        value = t.raw("topics")
        if (
            not isinstance(value, list)
            or not value
            or not all(isinstance(v, str) and v.strip() for v in value)
        ):
            raise t.error("topics", f"must be a non-empty list of topic names, got {value!r}")
        if len(set(value)) != len(value):
            raise t.error("topics", f"lists a topic twice: {value!r}")
        options["topics"] = list(value)
        return str(value[0])
    if not t.has("topic"):
        hint = " (or topics = [...], one per thruster)" if role is Role.THRUSTERS else ""
        raise t.error("topic", f'missing: add topic = "/name"{hint}')
    return t.string("topic")


def _msgtype(role: Role, t: Table) -> str | None:
    if not t.has("type"):
        return None
    value = t.string("type")
    if not _TYPE_RE.match(value):
        raise t.error("type", f"must look like package/msg/Name, got {value!r}")
    msgtype = normalise_msgtype(value)
    known = MESSAGE_TYPES[role]
    by_path = role in FIELD_PATH_ROLES and (t.has("field") or t.has("fields"))
    if msgtype not in known and not by_path:
        listing = ", ".join(known)
        hint = ' (or give field = "NAME" to read a numeric field of any message)'
        raise t.error(
            "type",
            f"{msgtype} cannot feed {role.value}: use one of {listing}"
            + (hint if role in FIELD_PATH_ROLES else ""),
        )
    return msgtype


def _field_options(role: Role, t: Table, options: dict[str, object]) -> None:
    """``field``, ``fields``, ``valid_field`` and ``scale``: values read by field path."""
    shape = FIELD_PATH_ROLES.get(role)
    if t.has("field") and t.has("fields"):
        raise t.error("fields", 'give either field = "..." or fields = [...], not both')
    if t.has("field"):
        if shape == "three":
            raise t.error("field", 'the DVL needs three paths: give fields = ["x", "y", "z"]')
        options["field"] = _field_path(t, "field", t.raw("field"))
    if t.has("fields"):
        value = t.raw("fields")
        if not isinstance(value, list) or not value:
            raise t.error("fields", f"must be a non-empty list of field paths, got {value!r}")
        paths = [_field_path(t, "fields", v) for v in value]
        if shape == "three" and len(paths) != 3:
            raise t.error("fields", f"the DVL needs three paths (x, y, z), got {len(paths)}")
        if len(set(paths)) != len(paths):
            raise t.error("fields", f"lists a field twice: {paths!r}")
        options["fields"] = paths
    if t.has("valid_field"):
        if "fields" not in options:
            raise t.error("valid_field", "only applies with fields = [...]")
        options["valid_field"] = _field_path(t, "valid_field", t.raw("valid_field"))
    if t.has("scale"):
        if "field" not in options and "fields" not in options:
            raise t.error("scale", 'only applies to values read by field = "..." or fields')
        scale = t.number("scale", unit="SI units per message unit")
        if scale == 0.0:
            raise t.error("scale", "must not be zero")
        options["scale"] = scale
    if ("field" in options or "fields" in options) and t.has("channels"):
        raise t.error("channels", "only applies to an array message, not with field paths")


def _field_path(t: Table, key: str, value: object) -> str:
    if not isinstance(value, str) or not _FIELD_RE.match(value):
        raise t.error(
            key,
            f'must be a field name or path like "depth", "pose.pose.position.z" or "fin[0]", '
            f"got {value!r}",
        )
    return value


def _heading_options(t: Table, msgtype: str | None, options: dict[str, object]) -> None:
    """``unit`` and ``direction`` of a heading scalar (a Float64/Float32 or a field path)."""
    scalar = "field" in options or msgtype in HEADING_SCALAR_TYPES
    for key, choices in (("unit", HEADING_UNITS), ("direction", HEADING_DIRECTIONS)):
        if not t.has(key):
            continue
        if msgtype is not None and not scalar:
            raise t.error(key, f"only applies to a heading value, not to {msgtype}")
        options[key] = t.choice(key, choices)


#: Message types whose value is a heading (``[topics.ahrs]``).
HEADING_SCALAR_TYPES = ("std_msgs/msg/Float64", "std_msgs/msg/Float32")


def _unit(role: Role, t: Table) -> str | None:
    if role not in (Role.MAGNETOMETER, Role.DEPTH) or not t.has("unit"):
        return None
    unit = t.string("unit").strip()
    if role is Role.MAGNETOMETER:
        if unit_factor(Quantity.MAGNETIC_FIELD, unit) is None:
            units = accepted_units(Quantity.MAGNETIC_FIELD)
            raise t.error("unit", f"{unit!r} is not a magnetic field unit: use {units}")
        return unit
    if unit_factor(Quantity.PRESSURE, unit) is None and unit_factor(Quantity.LENGTH, unit) is None:
        raise t.error(
            "unit",
            f"{unit!r} is neither a pressure unit ({accepted_units(Quantity.PRESSURE)}) nor a "
            f"depth unit ({accepted_units(Quantity.LENGTH)})",
        )
    return unit


#: The unit keys of ``[topics.imu]``, the quantity each gives and the accepted units.
IMU_UNIT_KEYS: dict[str, Quantity] = {
    "gyro_unit": Quantity.ANGULAR_RATE,
    "accel_unit": Quantity.ACCELERATION,
}
#: The units a driver may publish in, per ``[topics.imu]`` key (the first is the default).
IMU_UNITS: dict[str, tuple[str, ...]] = {
    "gyro_unit": ("rad/s", "deg/s"),
    "accel_unit": ("m/s^2", "g"),
}


def _imu_unit(t: Table, key: str, quantity: Quantity) -> str:
    unit = t.string(key).strip()
    units = IMU_UNITS[key]
    if unit not in units or unit_factor(quantity, unit) is None:
        listing = ", ".join(f'"{u}"' for u in units)
        raise t.error(
            key,
            f"{unit!r} is not one of the {quantity.value} units IMU drivers publish: use {listing}",
        )
    return unit


def imu_unit(spec: TopicSpec, key: str) -> str:
    """The unit of ``key`` (``gyro_unit`` or ``accel_unit``) in ``spec`` (SI when unset)."""
    value = spec.options.get(key)
    return value if isinstance(value, str) else IMU_UNITS[key][0]


def imu_unit_factor(spec: TopicSpec, key: str) -> float:
    """Factor from the unit of ``key`` in ``spec`` to SI (rad/s or m/s^2)."""
    unit = imu_unit(spec, key)
    factor = unit_factor(IMU_UNIT_KEYS[key], unit)
    if factor is None or unit not in IMU_UNITS[key]:
        listing = ", ".join(f'"{u}"' for u in IMU_UNITS[key])
        raise ConfigError(
            f"[topics.imu] {key} = {unit!r} is not a unit for topic {spec.topic}: use {listing}"
        )
    return factor


def _thruster_options(t: Table, msgtype: str | None, options: dict[str, object]) -> None:
    if t.has("channels"):
        value = t.raw("channels")
        if (
            not isinstance(value, list)
            or not value
            or not all(isinstance(c, int) and not isinstance(c, bool) and c >= 0 for c in value)
        ):
            raise t.error(
                "channels", f"must be a non-empty list of indices >= 0 (0 = first), got {value!r}"
            )
        if len(set(value)) != len(value):
            raise t.error("channels", f"uses a channel twice: {value!r}")
        options["channels"] = list(value)
    if t.has("input_scale"):
        scale = t.number("input_scale", unit="input units per message unit")
        if scale == 0.0:
            raise t.error("input_scale", "must not be zero")
        options["input_scale"] = scale
    if t.has("pwm_neutral_us"):
        options["pwm_neutral_us"] = t.number("pwm_neutral_us", unit="microseconds", positive=True)
    if t.has("pwm_per_unit_input"):
        per_unit = t.number("pwm_per_unit_input", unit="microseconds per input unit")
        if per_unit == 0.0 or not math.isfinite(per_unit):
            raise t.error("pwm_per_unit_input", "must be a non-zero number of microseconds")
        options["pwm_per_unit_input"] = per_unit
    is_rcout = msgtype == "mavros_msgs/msg/RCOut"
    pwm_keys = [k for k in ("pwm_neutral_us", "pwm_per_unit_input") if k in options]
    if pwm_keys and msgtype is not None and not is_rcout:
        raise t.error(pwm_keys[0], f"only applies to mavros_msgs/msg/RCOut, not {msgtype}")
    if is_rcout and "pwm_per_unit_input" not in options:
        raise t.error(
            "pwm_per_unit_input",
            "missing: RCOut carries PWM microseconds; give the microseconds per input unit "
            "(e.g. 400 for inputs in [-1, 1] on 1100-1900 us)",
        )
    if is_rcout and "channels" not in options:
        raise t.error("channels", "missing: RCOut needs the PWM channel index of each thruster")
    if "topics" in options and msgtype is not None and msgtype != _FLOAT_STAMPED:
        raise t.error("topics", f"one topic per thruster needs {_FLOAT_STAMPED}, not {msgtype}")


_FLOAT_STAMPED = "uuv_gazebo_ros_plugins_msgs/msg/FloatStamped"


def topics_to_toml(topics: dict[str, TopicSpec]) -> dict[str, Any]:
    """The ``[topics]`` tables that :func:`parse_topics` reads back to ``topics``."""
    document: dict[str, Any] = {}
    for role, spec in topics.items():
        table: dict[str, Any] = {}
        if "topics" not in spec.options:
            table["topic"] = spec.topic
        if spec.msgtype is not None:
            table["type"] = spec.msgtype
        table["convention"] = spec.convention.value
        if spec.unit is not None:
            table["unit"] = spec.unit
        if spec.time_offset_ns:
            table["time_offset_s"] = spec.time_offset_ns * 1e-9
        table.update(spec.options)
        document[role] = table
    return document
