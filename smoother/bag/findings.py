"""Findings about a mission's data, the decision taken for each, and the report.

Every check of the ingestion (docs/ingestion.md lists them) ends in a
:class:`Finding` with one :class:`Decision`:

- ``keep``: reported only; the data is used as it is (gaps, a saturated IMU).
- ``repair``: the data was corrected and is used (sorted stamps, a clock jump
  re-based, broken header stamps replaced by log time).
- ``drop``: the affected samples were removed (NaN samples, exact duplicates).
- ``flag``: DVL reports kept in the stream with ``valid = False`` (never fused,
  still shown in reports).
- ``fail``: the mission cannot be read as configured (no IMU, a missing type
  definition, a unit that cannot be right); :func:`~smoother.bag.read_mission`
  raises :class:`~smoother.errors.BagError` with the finding's message.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any


class Decision(StrEnum):
    """What was done about a finding."""

    KEEP = "keep"
    REPAIR = "repair"
    DROP = "drop"
    FLAG = "flag"
    FAIL = "fail"


class Check(StrEnum):
    """The kinds of findings."""

    MISSING_TOPIC = "missing_topic"
    TYPE_MISMATCH = "type_mismatch"
    UNSUPPORTED_TYPE = "unsupported_type"
    MISSING_DEFINITION = "missing_definition"
    EMPTY_TOPIC = "empty_topic"
    LOG_TIME = "log_time"
    ZERO_STAMPS = "zero_stamps"
    CLOCK_OFFSET = "clock_offset"
    CLOCK_JUMP = "clock_jump"
    STAMP_SPIKE = "stamp_spike"
    OUT_OF_ORDER = "out_of_order"
    DUPLICATE = "duplicate"
    CONFLICTING_STAMP = "conflicting_stamp"
    NON_FINITE = "non_finite"
    GAP = "gap"
    DVL_INVALID_FLAG = "dvl_invalid_flag"
    DVL_SENTINEL = "dvl_sentinel"
    DVL_ZERO = "dvl_zero_velocity"
    DVL_IMPLAUSIBLE = "dvl_implausible"
    DVL_WATER_TRACK = "dvl_water_track"
    MISSING_FIELD = "missing_field"
    SATURATED = "saturated"
    IMPLAUSIBLE = "implausible"
    UPSIDE_DOWN = "upside_down"
    GYRO_UNIT = "gyro_unit"
    DVL_MOUNTING = "dvl_mounting"
    THRUSTER_COUNT = "thruster_count"
    THRUSTER_RANGE = "thruster_range"
    THRUSTER_START = "thruster_start"


@dataclass(frozen=True)
class ConfigFix:
    """The configuration change a finding proposes: ``key = value`` in ``[table]``
    (``table`` dotted, e.g. ``topics.imu`` or ``sensors.dvl.mounting``)."""

    table: str
    key: str
    value: Any

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return {"table": self.table, "key": self.key, "value": self.value}


@dataclass(frozen=True)
class Finding:
    """One thing noticed about one topic, with the decision taken.

    ``count``: messages or samples affected. ``t_ns``: the first affected
    stamp (measurement time, ns) when there is one. ``message``: one line that
    names the topic, says what was seen and what was done or how to fix it;
    ``fix``: that fix as a configuration change, where it is one.
    """

    check: Check
    decision: Decision
    message: str
    role: str | None = None
    topic: str | None = None
    count: int = 0
    t_ns: int | None = None
    fix: ConfigFix | None = None

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (``fix`` only when there is one)."""
        document: dict[str, Any] = {
            "check": self.check.value,
            "decision": self.decision.value,
            "role": self.role,
            "topic": self.topic,
            "count": self.count,
            "t_ns": self.t_ns,
            "message": self.message,
        }
        if self.fix is not None:
            document["fix"] = self.fix.to_json()
        return document


class Findings:
    """Collects findings in the order they are made."""

    def __init__(self) -> None:
        self.items: list[Finding] = []

    def add(
        self,
        check: Check,
        decision: Decision,
        message: str,
        *,
        role: str | None = None,
        topic: str | None = None,
        count: int = 0,
        t_ns: int | None = None,
        fix: ConfigFix | None = None,
    ) -> None:
        """Record one finding."""
        self.items.append(Finding(check, decision, message, role, topic, count, t_ns, fix))


@dataclass(frozen=True)
class Gap:
    """A pause in a stream longer than three nominal periods: start stamp and length, ns."""

    start_ns: int
    duration_ns: int


@dataclass(frozen=True)
class TopicStats:
    """Statistics of one role's stream after validation.

    ``messages``: messages read; ``samples``: samples in the stream;
    ``invalid``: DVL reports with ``valid = False``. ``rate_hz``: 1 / median
    sample interval; ``nominal_rate_hz``: the configured rate (or the measured
    one). ``stamp``: ``header`` or ``log``. ``latency_s``: median of log time
    minus header stamp (NaN for log-time topics). ``gaps``: the longest gaps,
    longest first (at most :data:`MAX_LISTED_GAPS`); ``gap_count``: all of them.
    """

    role: str
    topic: str
    msgtype: str
    messages: int
    samples: int
    invalid: int
    t_start_ns: int
    t_end_ns: int
    rate_hz: float
    nominal_rate_hz: float
    stamp: str
    latency_s: float
    gap_count: int
    gaps: tuple[Gap, ...] = field(default=())

    @property
    def span_s(self) -> float:
        """Time from the first to the last sample, s."""
        return (self.t_end_ns - self.t_start_ns) * 1e-9

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (NaN becomes null)."""
        return {
            "role": self.role,
            "topic": self.topic,
            "type": self.msgtype,
            "messages": self.messages,
            "samples": self.samples,
            "invalid": self.invalid,
            "t_start_ns": self.t_start_ns,
            "t_end_ns": self.t_end_ns,
            "span_s": self.span_s,
            "rate_hz": _finite_or_none(self.rate_hz),
            "nominal_rate_hz": _finite_or_none(self.nominal_rate_hz),
            "stamp": self.stamp,
            "latency_s": _finite_or_none(self.latency_s),
            "gap_count": self.gap_count,
            "gaps": [
                {"start_ns": g.start_ns, "duration_s": g.duration_ns * 1e-9} for g in self.gaps
            ],
        }


MAX_LISTED_GAPS = 10


def _finite_or_none(value: float) -> float | None:
    return value if math.isfinite(value) else None


#: Decisions that changed the data the estimators see (the mission's repairs, in a wide sense).
DATA_CHANGES = (Decision.REPAIR, Decision.DROP, Decision.FLAG)


@dataclass(frozen=True)
class ValidationReport:
    """Per-topic statistics and every finding of one mission's ingestion."""

    source: str
    topics: tuple[TopicStats, ...]
    findings: tuple[Finding, ...]

    @property
    def failures(self) -> tuple[Finding, ...]:
        """Findings that stop the mission from being read."""
        return tuple(f for f in self.findings if f.decision is Decision.FAIL)

    def with_findings(self, findings: tuple[Finding, ...]) -> ValidationReport:
        """This report with ``findings`` added after its own."""
        return ValidationReport(self.source, self.topics, self.findings + findings)

    def for_role(self, role: str) -> TopicStats | None:
        """The statistics of ``role``, if it was read."""
        return next((t for t in self.topics if t.role == role), None)

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict: source, topics, findings, and whether anything failed."""
        return {
            "source": self.source,
            "ok": not self.failures,
            "topics": [t.to_json() for t in self.topics],
            "findings": [f.to_json() for f in self.findings],
        }


def repair_records(report: ValidationReport) -> list[dict[str, Any]]:
    """The findings of ``report`` that changed the data (repairs, drops, flags), as the JSON
    records ``hydronav inspect --json`` shows them: ``summary.json``'s ``repairs``."""
    return [f.to_json() for f in report.findings if f.decision in DATA_CHANGES]


def repairs_line(records: list[dict[str, Any]]) -> str | None:
    """One line for stderr that counts ``records`` (of :func:`repair_records`) by decision
    and names the kinds, or None when there are none."""
    if not records:
        return None
    counts = {d: sum(r["decision"] == d.value for r in records) for d in DATA_CHANGES}
    done = {Decision.REPAIR: "repaired", Decision.DROP: "dropped", Decision.FLAG: "flagged"}
    parts = [f"{n} {done[d]}" for d, n in counts.items() if n]
    kinds = sorted({f"{r['check']} ({r['topic']})" for r in records})
    shown = ", ".join(kinds[:_LINE_KINDS]) + (", ..." if len(kinds) > _LINE_KINDS else "")
    return f"hydronav: data repairs: {', '.join(parts)}: {shown}; summary.json lists them"


#: Kinds of repair named in the stderr line.
_LINE_KINDS = 4
