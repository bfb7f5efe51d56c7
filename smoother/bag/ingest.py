"""One pass over the navigation topics of open bags, into validated streams.

1. Plan: for each configured role, find its topic(s), check the type against
   the config and the adapters, and that the bag defines the type (else a
   ``fail`` finding naming the fix, e.g. ``--msg-dir``).
2. Read: only the planned connections are read (rosbags filters them before
   anything is deserialised, so camera and sonar topics cost almost nothing);
   each message goes to its topic's decoder (:mod:`smoother.bag.decoders`).
3. Per role, IMU first (its clock is the reference): time base
   (:mod:`smoother.bag.timebase`), conversion by the adapter, then the checks of
   :mod:`smoother.bag.validation`.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import partial

import numpy as np
from rosbags.interfaces import Connection

from smoother.bag.adapters import Adapter, Conversion, adapter_class
from smoother.bag.adapters.field_path import configured_paths, uses_field_paths
from smoother.bag.adapters.float_stamped import merge_zero_order_hold
from smoother.bag.adapters.orientation import IMPLICIT, check_attitude
from smoother.bag.decoders import (
    Decoder,
    FieldDecoder,
    FixedLayoutDecoder,
    float_layout,
    has_header,
)
from smoother.bag.field_paths import field_path_problem
from smoother.bag.findings import Check, Decision, Findings, TopicStats, ValidationReport
from smoother.bag.reader import DAMAGE_ERRORS, BagSet, describe_damage
from smoother.bag.selective import selected_messages
from smoother.bag.timebase import Timing, resolve_time
from smoother.bag.validation import (
    Stream,
    check_dvl,
    check_imu,
    check_mag,
    check_thrusters,
    drop_implausible,
    drop_non_finite,
    drop_outside_span,
    order,
    stream_stats,
)
from smoother.config.model import TopicSpec
from smoother.config.topics import imu_unit
from smoother.errors import BagError
from smoother.roles import MESSAGE_TYPES, Role
from smoother.streams import AttitudeSamples, DvlSamples, ImuSamples, MagSamples, ThrusterInputs

ProgressCallback = Callable[[int, int], None]
#: Messages between two progress callbacks.
PROGRESS_EVERY = 8192
_READ_ERRORS: tuple[type[Exception], ...] = (*DAMAGE_ERRORS, OSError)


@dataclass(frozen=True)
class Ingested:
    """Validated streams by role (roles that could not be read are absent) and the report."""

    streams: dict[str, Stream]
    report: ValidationReport


@dataclass
class _TopicPlan:
    """How one topic of a role is read."""

    role: str
    topic: str
    msgtype: str
    adapter: Adapter
    decoder: Decoder
    connections: list[Connection]
    messages: int


def ingest(
    bags: BagSet,
    topics: Mapping[str, TopicSpec],
    conversion: Conversion,
    *,
    progress: ProgressCallback | None = None,
) -> Ingested:
    """Read and validate the configured roles of ``bags`` (see the module doc)."""
    findings = Findings()
    plans: dict[str, list[_TopicPlan]] = {}
    if Role.IMU.value not in topics:
        imu_types = MESSAGE_TYPES[Role.IMU]
        findings.add(
            Check.MISSING_TOPIC,
            Decision.FAIL,
            f"{bags.label}: no IMU topic ({', '.join(imu_types)}) in the bag: hydronav "
            "needs an IMU",
            role=Role.IMU.value,
        )
    for role in Role:
        spec = topics.get(role.value)
        if spec is None:
            continue
        role_plans = _plan_role(bags, spec, conversion, findings)
        if role_plans is not None:
            plans[role.value] = role_plans
    _read(bags, [p for role_plans in plans.values() for p in role_plans], progress)

    streams: dict[str, Stream] = {}
    stats: list[TopicStats] = []
    reference: float | None = None
    imu_span: tuple[int, int] | None = None
    for role in Role:
        role_plans = plans.get(role.value)
        if not role_plans:
            continue
        result = _process_role(
            role,
            topics[role.value],
            role_plans,
            conversion=conversion,
            findings=findings,
            reference_latency_ns=reference,
            imu_span_ns=imu_span,
        )
        if result is None:
            continue
        stream, topic_stats, latency = result
        if role is Role.IMU:
            reference = latency if np.isfinite(latency) else 0.0
            imu_span = (int(stream.t_ns[0]), int(stream.t_ns[-1]))
        streams[role.value] = stream
        stats.append(topic_stats)
    report = ValidationReport(
        source=bags.label, topics=tuple(stats), findings=tuple(findings.items)
    )
    return Ingested(streams=streams, report=report)


def _plan_role(
    bags: BagSet, spec: TopicSpec, conversion: Conversion, findings: Findings
) -> list[_TopicPlan] | None:
    names = spec.options.get("topics")
    topic_names = [str(t) for t in names] if isinstance(names, list) else [spec.topic]
    if (
        spec.role == Role.THRUSTERS
        and isinstance(names, list)
        and conversion.thruster_count is not None
        and len(topic_names) != conversion.thruster_count
    ):
        findings.add(
            Check.THRUSTER_COUNT,
            Decision.FAIL,
            f"[topics.thrusters] topics lists {len(topic_names)} topics but the vehicle has "
            f"{conversion.thruster_count} thrusters: give one topic per thruster",
            role=spec.role,
        )
        return None
    plans = []
    for topic in topic_names:
        plan = _plan_topic(bags, spec, topic, conversion, findings)
        if plan is None:
            return None
        plans.append(plan)
    return plans


def _plan_topic(
    bags: BagSet, spec: TopicSpec, topic: str, conversion: Conversion, findings: Findings
) -> _TopicPlan | None:
    role = spec.role

    def fail(check: Check, message: str) -> None:
        if not spec.options.get(IMPLICIT):  # an IMU topic's own orientation is optional
            findings.add(check, Decision.FAIL, message, role=role, topic=topic)

    connections = bags.connections(topic)
    if not connections:
        candidates = [
            f"{t} ({i.msgtype})"
            for t, i in bags.topics().items()
            if i.msgtype in MESSAGE_TYPES[Role(role)]
        ]
        fail(
            Check.MISSING_TOPIC,
            f"{bags.label}: topic {topic} of [topics.{role}] is not in the bag; "
            + (
                f"{role} topics there: {', '.join(candidates)}"
                if candidates
                else f"it has no {role} topic at all"
            ),
        )
        return None
    msgtypes = sorted({c.msgtype for c in connections})
    if len(msgtypes) > 1:
        fail(Check.TYPE_MISMATCH, f"topic {topic} carries several types: {', '.join(msgtypes)}")
        return None
    msgtype = msgtypes[0]
    if spec.msgtype is not None and spec.msgtype != msgtype:
        fail(
            Check.TYPE_MISMATCH,
            f"topic {topic} is {msgtype} in the bag but [topics.{role}] says type = "
            f'"{spec.msgtype}": fix or remove the type',
        )
        return None
    adapter_type = adapter_class(spec, msgtype)
    if adapter_type is None:
        fail(
            Check.UNSUPPORTED_TYPE,
            f"topic {topic} is {msgtype}, which cannot feed {role}: use a topic of "
            f"{', '.join(MESSAGE_TYPES[Role(role)])}",
        )
        return None
    missing = bags.missing_definitions(msgtype)
    if missing:
        package = msgtype.split("/")[0]
        fail(
            Check.MISSING_DEFINITION,
            f"{bags.label}: topic {topic}: the bag has no definition of {', '.join(missing)}: "
            f"pass --msg-dir DIR with DIR/{package}/msg/{msgtype.split('/')[-1]}.msg",
        )
        return None
    if uses_field_paths(spec):
        paths = [*configured_paths(spec)]
        valid = spec.options.get("valid_field")
        problem = field_path_problem(
            bags.typestore, msgtype, paths + ([valid] if isinstance(valid, str) else [])
        )
        if problem is not None:
            fail(Check.MISSING_FIELD, f"topic {topic} of [topics.{role}]: {problem}")
            return None
    # The count is the metadata's (a damaged metadata.yaml may say 0): emptiness is
    # decided by what is read.
    messages = sum(c.msgcount for c in connections)
    adapter = adapter_type(spec, conversion, findings)
    return _TopicPlan(
        role=role,
        topic=topic,
        msgtype=msgtype,
        adapter=adapter,
        decoder=_decoder(bags, topic, msgtype, adapter),
        connections=list(connections),
        messages=messages,
    )


def _decoder(bags: BagSet, topic: str, msgtype: str, adapter: Adapter) -> Decoder:
    store = bags.typestore
    paths = adapter.field_paths()
    layout = float_layout(store, msgtype, ros2=bags.is_ros2)
    if not adapter.uses_extra and layout is not None and all(p in layout for p in paths):
        return FixedLayoutDecoder(topic, layout, paths, ros2=bags.is_ros2)
    deserialize = store.deserialize_cdr if bags.is_ros2 else store.deserialize_ros1
    return FieldDecoder(
        topic,
        partial(deserialize, typename=msgtype),
        paths,
        header=has_header(store, msgtype),
        extra=adapter.extra if adapter.uses_extra else None,
        extra_width=adapter.extra_width,
    )


def _read(bags: BagSet, plans: list[_TopicPlan], progress: ProgressCallback | None) -> None:
    """Feed every message of the planned connections to its decoder, in log-time order."""
    if not plans:
        return
    by_topic: dict[str, list[Callable[[int, bytes], None]]] = {}
    for plan in plans:
        by_topic.setdefault(plan.topic, []).append(plan.decoder.feed)
    feeds = {topic: _fan_out(decoders) for topic, decoders in by_topic.items()}
    connections = list({id(c): c for p in plans for c in p.connections}.values())
    total = sum(p.messages for p in {p.topic: p for p in plans}.values())
    topic = ""
    done = 0
    try:
        for done, (connection, log_ns, raw) in enumerate(selected_messages(bags, connections), 1):
            topic = connection.topic
            feeds[topic](log_ns, raw)
            if progress is not None and done % PROGRESS_EVERY == 0:
                progress(done, total)
    except _READ_ERRORS as err:
        raise BagError(
            f"{bags.label}: reading stopped after {done} of {total} messages: "
            f"{describe_damage(err)}"
        ) from err
    except (struct.error, IndexError, ValueError, TypeError, UnicodeDecodeError) as err:
        raise BagError(
            f"{bags.label}: topic {topic}: message {done} cannot be decoded ({err}): the bag is "
            "damaged or its type definition does not match the data"
        ) from err
    if progress is not None:
        progress(done, total)


def _fan_out(feeds: list[Callable[[int, bytes], None]]) -> Callable[[int, bytes], None]:
    """One feed for a topic that several roles read (a command message with thrusters and
    fins, an IMU message with its orientation)."""
    if len(feeds) == 1:
        return feeds[0]

    def feed(log_ns: int, raw: bytes) -> None:
        for each in feeds:
            each(log_ns, raw)

    return feed


def _process_role(
    role: Role,
    spec: TopicSpec,
    plans: list[_TopicPlan],
    *,
    conversion: Conversion,
    findings: Findings,
    reference_latency_ns: float | None,
    imu_span_ns: tuple[int, int] | None = None,
) -> tuple[Stream, TopicStats, float] | None:
    """The validated stream of one role, its statistics and its median latency."""
    parts: list[tuple[Stream, Timing]] = []
    finished = [plan.decoder.finish() for plan in plans]
    quiet = bool(spec.options.get(IMPLICIT))
    for plan, decoded in zip(plans, finished, strict=True):
        if len(decoded) == 0:
            if quiet:
                return None
            findings.add(
                Check.EMPTY_TOPIC,
                Decision.FAIL if role is Role.IMU else Decision.KEEP,
                f"topic {plan.topic} of [topics.{role.value}] has no messages"
                + ("" if role is Role.IMU else f": the mission has no {role.value} data"),
                role=role.value,
                topic=plan.topic,
            )
            return None
    for plan, decoded in zip(plans, finished, strict=True):
        timing = resolve_time(
            decoded,
            spec,
            findings,
            topic=plan.topic,
            reference_latency_ns=None if role is Role.IMU else reference_latency_ns,
        )
        converted = plan.adapter.convert(timing.t_ns, decoded.values[timing.keep])
        parts.append((order(converted, findings, role=role.value, topic=plan.topic), timing))
    label = plans[0].topic if len(plans) == 1 else f"{plans[0].topic} (+{len(plans) - 1} more)"
    stream: Stream
    if len(parts) > 1:
        columns = [p for p, _ in parts if isinstance(p, ThrusterInputs)]
        if len(columns) != len(parts):
            raise BagError(f"{label}: several topics can only feed [topics.thrusters]")
        merged, skipped = merge_zero_order_hold(columns)
        if skipped:
            findings.add(
                Check.THRUSTER_START,
                Decision.DROP,
                f"thruster topics {label}: {skipped} stamps before every thruster has reported "
                "were dropped",
                role=role.value,
                topic=label,
                count=skipped,
            )
        stream = merged
    else:
        stream = parts[0][0]
    if imu_span_ns is not None:
        stream = drop_outside_span(stream, findings, imu_span_ns, role=role.value, topic=label)
    stream = _validated(role, spec, stream, findings=findings, conversion=conversion, topic=label)
    if len(stream) == 0:
        if quiet:
            return None
        findings.add(
            Check.EMPTY_TOPIC,
            Decision.FAIL if role is Role.IMU else Decision.KEEP,
            f"topic {label}: no usable {role.value} samples remain after validation",
            role=role.value,
            topic=label,
        )
        return None
    timing = parts[0][1]
    stats = stream_stats(
        stream,
        findings,
        role=role.value,
        topic=label,
        msgtype=plans[0].msgtype,
        messages=sum(len(d) for d in finished),
        nominal_rate_hz=conversion.nominal_rate_hz.get(role.value),
        stamp=timing.stamp.value,
        latency_ns=timing.latency_ns,
    )
    return stream, stats, timing.latency_ns


def _validated(
    role: Role,
    spec: TopicSpec,
    stream: Stream,
    *,
    findings: Findings,
    conversion: Conversion,
    topic: str,
) -> Stream:
    if isinstance(stream, DvlSamples):
        return check_dvl(stream, findings, conversion.limits, topic=topic)
    if isinstance(stream, AttitudeSamples):
        return check_attitude(stream, findings, topic=topic)
    stream = drop_non_finite(stream, findings, role=role.value, topic=topic)
    # The stream checks (wrong unit, convention) first: they name the fix, where the
    # per-sample limits would drop every sample of a stream in the wrong unit.
    if isinstance(stream, ImuSamples):
        check_imu(
            stream, findings, conversion, topic=topic, accel_unit=imu_unit(spec, "accel_unit")
        )
    elif isinstance(stream, MagSamples):
        check_mag(stream, findings, topic=topic, unit=spec.unit)
    elif isinstance(stream, ThrusterInputs):
        check_thrusters(stream, findings, conversion, topic=topic)
    return drop_implausible(stream, findings, conversion, topic=topic)
