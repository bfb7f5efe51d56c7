"""Auto-detection: a proposed ``[topics]`` section from the message types in a bag.

Detection goes by message type (never by guessing a frame convention from
data): the IMU is a ``sensor_msgs/Imu`` topic, the DVL a DVL driver message or
a twist topic with ``dvl`` in its name, depth a ``FluidPressure`` topic or a
``Float64`` with ``depth`` in its name, thrusters a ``Float64MultiArray`` with
``thrust`` in its name, ``FloatStamped`` thruster topics or ``RCOut``. Where
several topics fit a role they are ranked by plausibility (:func:`rank`): the
name (``pressure``, ``depth``, ``bar30``, ``dvl``, ... count for a topic;
``leak``, ``temperature``, ``battery``, ... against it), the values when a
:data:`Probe` can read them (a pressure that gives a depth in some unit and
changes with it; a constant one is a housing or leak sensor), then the
message count. The others are listed, with why they were passed over, in a
comment and in :attr:`Suggestion.passed_over`. A FluidPressure topic gets the
pressure unit that makes its values a plausible depth (``Pa`` when nothing is
known). Values a type cannot tell (conventions, PWM maps) are given their
documented defaults with a comment saying what to check.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from dataclasses import dataclass, field

from smoother.bag.adapters.dvl_msgs import DvlMsgsAdapter
from smoother.bag.adapters.float_stamped import FloatStampedAdapter
from smoother.bag.adapters.rcout import DEFAULT_PWM_NEUTRAL_US
from smoother.bag.adapters.waterlinked import WaterLinkedA50Adapter
from smoother.bag.reader import TopicInfo
from smoother.config.model import Convention, TopicSpec
from smoother.config.topics import topics_to_toml
from smoother.roles import MESSAGE_TYPES, Role, Stamp

_DVL_DRIVER_TYPES = (
    "waterlinked_a50_ros_driver/msg/DVL",
    "uuv_sensor_ros_plugins_msgs/msg/DVL",
    "marine_acoustic_msgs/msg/Dvl",
    "dvl_msgs/msg/DVL",
)
#: Water Linked's drivers report in the DVL's own frame: x forward, y right, z down.
_WATER_LINKED_TYPES = (*WaterLinkedA50Adapter.msgtypes, *DvlMsgsAdapter.msgtypes)
#: The roles a suggestion reports missing when no topic fits (AHRS and fins are rare).
_CORE_ROLES = (Role.IMU, Role.MAGNETOMETER, Role.DVL, Role.DEPTH, Role.THRUSTERS)
_TWIST_TYPES = ("geometry_msgs/msg/TwistWithCovarianceStamped", "geometry_msgs/msg/TwistStamped")
_HEADERLESS = ("std_msgs/msg/Float64", "std_msgs/msg/Float64MultiArray")
#: RCOut guesses: eight outputs (a BlueROV2 Heavy), 1100-1900 us for inputs in [-1, 1].
DEFAULT_RCOUT_THRUSTERS = 8
DEFAULT_PWM_PER_UNIT_INPUT = 400.0


#: Words in a topic name that make it likelier (+1 each) for a role.
ROLE_WORDS: dict[Role, tuple[str, ...]] = {
    Role.IMU: ("imu",),
    Role.MAGNETOMETER: ("mag",),
    Role.DVL: ("dvl", "doppler", "bottom"),
    Role.DEPTH: ("pressure", "depth", "bar30", "bar02", "baro", "paro", "keller"),
    Role.THRUSTERS: ("thrust", "motor"),
    Role.FINS: ("fin", "rudder", "plane", "elevator"),
}
#: Words that name another quantity or a housing sensor (-2 each).
OTHER_WORDS = ("leak", "temperature", "temp", "battery", "internal", "housing", "humidity")


@dataclass(frozen=True)
class Plausibility:
    """What a topic's values say about it for a role (from a :data:`Probe`).

    ``score``: +1 plausible, 0 unknown, -2 implausible; ``reason``: one phrase;
    ``unit``: the unit its values need, when one is found.
    """

    score: float
    reason: str
    unit: str | None = None


#: Reads a candidate topic's values for a role: (role, topic) -> plausibility, None if unread.
Probe = Callable[[Role, TopicInfo], Plausibility | None]


@dataclass(frozen=True)
class Suggestion:
    """A proposed mapping of roles to topics, with comments per role for the TOML.

    ``passed_over``: per role, the candidates not chosen, each with why.
    """

    source: str
    topics: dict[str, TopicSpec]
    comments: dict[str, list[str]] = field(default_factory=dict)
    missing: tuple[str, ...] = ()
    passed_over: dict[str, list[str]] = field(default_factory=dict)


@dataclass(frozen=True)
class Ranked:
    """A candidate topic with its plausibility score and the reasons for it."""

    info: TopicInfo
    score: float
    reasons: tuple[str, ...]
    unit: str | None


def rank(role: Role, candidates: list[TopicInfo], probe: Probe | None) -> list[Ranked]:
    """``candidates`` best first: name words, then values (``probe``), then message count."""
    ranked: list[Ranked] = []
    for info in candidates:
        name = info.topic.lower()
        reasons: list[str] = []
        score = 0.0
        good = [w for w in ROLE_WORDS[role] if w in name]
        bad = [w for w in OTHER_WORDS if re.search(rf"(^|[^a-z]){w}", name)]
        if good:
            score += len(good)
            reasons.append(f"name has {', '.join(good)}")
        if bad:
            score -= 2.0 * len(bad)
            reasons.append(f"name says {', '.join(bad)}")
        found = probe(role, info) if probe is not None else None
        if found is not None:
            score += found.score
            reasons.append(found.reason)
        ranked.append(
            Ranked(info, score, tuple(reasons), found.unit if found is not None else None)
        )
    return sorted(ranked, key=lambda r: (-r.score, -r.info.count, r.info.topic))


def suggest_topics(
    topics: dict[str, TopicInfo],
    *,
    source: str,
    thruster_count: int | None = None,
    probe: Probe | None = None,
) -> Suggestion:
    """Propose a ``[topics]`` mapping for a bag with these topics (``probe`` reads values)."""
    detector = _Detector(topics, probe)
    imu = detector.pick(Role.IMU, detector.of_types(MESSAGE_TYPES[Role.IMU]))
    if imu is not None:
        detector.add(Role.IMU, imu)
        detector.note(
            Role.IMU,
            "check convention: enu-flu is the ROS default, many marine drivers publish ned-frd",
        )
    mag = detector.pick(Role.MAGNETOMETER, detector.of_types(MESSAGE_TYPES[Role.MAGNETOMETER]))
    if mag is not None:
        detector.add(Role.MAGNETOMETER, mag)
    dvl = detector.pick(Role.DVL, detector.of_types(_DVL_DRIVER_TYPES)) or detector.pick(
        Role.DVL, detector.of_types(_TWIST_TYPES, "dvl")
    )
    if dvl is not None and dvl.msgtype in _WATER_LINKED_TYPES:
        detector.add(Role.DVL, dvl, convention=Convention.NED_FRD)
        detector.note(
            Role.DVL,
            "Water Linked DVLs report in their own frame: x forward, y right, z down (ned-frd)",
        )
    elif dvl is not None:
        detector.add(Role.DVL, dvl)
        detector.note(Role.DVL, "check the driver's axis convention")
    pressure = detector.pick(Role.DEPTH, detector.of_types(("sensor_msgs/msg/FluidPressure",)))
    if pressure is not None:
        unit = detector.units.get(pressure.topic) or "Pa"
        detector.add(Role.DEPTH, pressure, unit=unit)
        detector.note(
            Role.DEPTH,
            "FluidPressure is defined in Pa; some simulators publish kPa"
            + ("" if unit == "Pa" else f": these values give a depth in {unit}"),
        )
    else:
        depth = detector.pick(Role.DEPTH, detector.of_types(("std_msgs/msg/Float64",), "depth"))
        if depth is not None:
            detector.add(Role.DEPTH, depth, unit="m")
    detector.thrusters(thruster_count)
    detector.fins()
    missing = tuple(r.value for r in _CORE_ROLES if r.value not in detector.specs)
    return Suggestion(
        source=source,
        topics=detector.specs,
        comments=detector.comments,
        missing=missing,
        passed_over=detector.passed_over,
    )


class _Detector:
    """Picks topics by type and plausibility and accumulates specs and comments."""

    def __init__(self, topics: dict[str, TopicInfo], probe: Probe | None) -> None:
        self.topics = topics
        self.probe = probe
        self.specs: dict[str, TopicSpec] = {}
        self.comments: dict[str, list[str]] = {}
        self.passed_over: dict[str, list[str]] = {}
        self.units: dict[str, str] = {}

    def note(self, role: Role, comment: str) -> None:
        self.comments.setdefault(role.value, []).append(comment)

    def of_types(self, types: tuple[str, ...], name: str | None = None) -> list[TopicInfo]:
        return [
            i
            for i in self.topics.values()
            if i.msgtype in types and (name is None or name in i.topic.lower())
        ]

    def pick(self, role: Role, candidates: list[TopicInfo]) -> TopicInfo | None:
        if not candidates:
            return None
        probe = self.probe if len(candidates) > 1 or role is Role.DEPTH else None
        ranked = rank(role, candidates, probe)
        best = ranked[0]
        if best.unit is not None:
            self.units[best.info.topic] = best.unit
        others = [
            f"{r.info.topic} ({r.info.msgtype}, {r.info.count} messages"
            + (f"; {'; '.join(r.reasons)}" if r.reasons else "")
            + ")"
            for r in ranked[1:]
        ]
        if others:
            why = f"; {'; '.join(best.reasons)}" if best.reasons else ""
            self.note(role, f"chose {best.info.topic}{why}")
            self.note(role, f"other candidates: {', '.join(others)}")
            self.passed_over[role.value] = others
        return best.info

    def add(
        self,
        role: Role,
        info: TopicInfo,
        *,
        convention: Convention = Convention.ENU_FLU,
        unit: str | None = None,
        options: dict[str, object] | None = None,
        topics: list[str] | None = None,
    ) -> None:
        settings = dict(options or {})
        if topics is not None:
            settings["topics"] = topics
        if info.msgtype in _HEADERLESS:
            settings["stamp"] = Stamp.LOG.value
            self.note(
                role,
                "no header: measurement time = log time; set time_offset_s for the driver latency",
            )
        self.specs[role.value] = TopicSpec(
            role=role.value,
            topic=info.topic,
            msgtype=info.msgtype,
            convention=convention,
            unit=unit,
            options=settings,
        )

    def thrusters(self, thruster_count: int | None) -> None:
        role = Role.THRUSTERS
        array = self.pick(role, self.of_types(("std_msgs/msg/Float64MultiArray",), "thrust"))
        if array is not None:
            self.add(role, array)
            return
        stamped = sorted(
            self.of_types(FloatStampedAdapter.msgtypes), key=lambda i: _natural(i.topic)
        )
        if stamped:
            self.add(role, stamped[0], topics=[i.topic for i in stamped])
            self.note(role, "one topic per thruster: order them as the vehicle's thrusters")
            return
        rcout = self.pick(role, self.of_types(("mavros_msgs/msg/RCOut",)))
        if rcout is not None:
            count = thruster_count if thruster_count is not None else DEFAULT_RCOUT_THRUSTERS
            self.add(
                role,
                rcout,
                options={
                    "channels": list(range(count)),
                    "pwm_neutral_us": DEFAULT_PWM_NEUTRAL_US,
                    "pwm_per_unit_input": DEFAULT_PWM_PER_UNIT_INPUT,
                },
            )
            self.note(
                role,
                "check channels (one PWM output per thruster, 0 = first) and the PWM map: "
                "u = (pwm - pwm_neutral_us) / pwm_per_unit_input",
            )

    def fins(self) -> None:
        """A ``Float64MultiArray`` whose topic names fins (one angle per configured fin)."""
        role = Role.FINS
        array = self.pick(role, self.of_types(("std_msgs/msg/Float64MultiArray",), "fin"))
        if array is not None and array.topic not in {s.topic for s in self.specs.values()}:
            self.add(role, array)
            self.note(role, "one angle per [[vehicle.fins]] entry, in order, in its input_unit")


def _natural(name: str) -> list[object]:
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", name)]


def suggestion_toml(suggestion: Suggestion) -> str:
    """The suggestion as a commented ``[topics]`` TOML section."""
    lines = [
        f"# [topics] proposed by `hydronav inspect --suggest-config` for {suggestion.source}",
        "# from the message types in the bag: check every value (docs/ingestion.md).",
    ]
    for role in suggestion.missing:
        need = "required: hydronav cannot navigate without it" if role == Role.IMU else "optional"
        lines.append(f"# no {role} topic found ({need})")
    for role, table in topics_to_toml(suggestion.topics).items():
        lines.append("")
        lines.append(f"[topics.{role}]")
        lines.extend(f"# {c}" for c in suggestion.comments.get(role, []))
        lines.extend(f"{key} = {_toml_value(value)}" for key, value in table.items())
    return "\n".join(lines) + "\n"


def _toml_value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")
