"""``inspect_bags``: what a set of bags holds and whether it can be navigated.

Lists every topic (type, count, mean rate over the bag), reads the navigation
topics (those of ``config.topics``, or the auto-detected ones) through the
same ingestion as :func:`~smoother.bag.read_mission`, and returns the
validation report and a proposed ``[topics]`` section. Unlike
``read_mission`` it does not stop at ``fail`` findings: they are part of the
result.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from smoother.bag.adapters import Conversion
from smoother.bag.adapters.orientation import with_implicit_ahrs
from smoother.bag.dvl_mounting import (
    UNKNOWN_SENSORS,
    DepthInput,
    MountingFit,
    NoiseModel,
    fit_dvl_mounting,
    report_mounting,
)
from smoother.bag.findings import Finding, Findings, ValidationReport
from smoother.bag.gyro_unit import check_gyro_against_field
from smoother.bag.ingest import ingest
from smoother.bag.probe import topic_probe
from smoother.bag.reader import open_bags
from smoother.bag.suggest import Suggestion, suggest_topics, suggestion_toml
from smoother.bag.validation import Stream
from smoother.config.model import Config, Mounting, Sensors, TopicSpec
from smoother.roles import Role
from smoother.streams import DepthSamples, DvlSamples, ImuSamples


@dataclass(frozen=True)
class BagTopic:
    """One topic of the bags: type, message count, mean rate (Hz) and its role, if any."""

    topic: str
    msgtype: str
    count: int
    mean_rate_hz: float
    role: str | None

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return {
            "topic": self.topic,
            "type": self.msgtype,
            "count": self.count,
            "mean_rate_hz": self.mean_rate_hz,
            "role": self.role,
        }


#: Header stamps further than this from the recorder's clock run on another time base
#: (simulation time, a sensor's boot clock): a difference, not a latency, ns.
OTHER_TIME_BASE_NS = 3600 * 1_000_000_000


@dataclass(frozen=True)
class InspectionResult:
    """What :func:`inspect_bags` found.

    ``mapping``: the roles read (from the config, or detected: ``mapping_from``
    says which); ``report``: their validation; ``suggested_toml``: the detected
    ``[topics]`` section as TOML text; ``passed_over``: per role, the other
    candidate topics detection saw and why it did not choose them;
    ``dvl_mounting``: the DVL rotation fitted from the data (None without DVL);
    ``suggestion``: the detection ``suggested_toml`` writes.
    """

    paths: tuple[Path, ...]
    storage: str
    start_ns: int
    end_ns: int
    message_count: int
    topics: tuple[BagTopic, ...]
    mapping: dict[str, TopicSpec]
    mapping_from: str
    report: ValidationReport
    suggested_toml: str
    passed_over: dict[str, list[str]] = field(default_factory=dict)
    dvl_mounting: MountingFit | None = None
    suggestion: Suggestion | None = None

    @property
    def duration_s(self) -> float:
        """Log-time span of the bags, s."""
        return max(0, self.end_ns - self.start_ns) * 1e-9

    @property
    def header_clock_offset_s(self) -> float | None:
        """Recorder time minus header time of the header-stamped topics, s, when that is more
        than :data:`OTHER_TIME_BASE_NS` (their median): the header clock is another time
        base, and the per-topic latencies are that difference. None otherwise."""
        latencies = [
            t.latency_s
            for t in self.report.topics
            if t.stamp == "header" and math.isfinite(t.latency_s)
        ]
        if not latencies:
            return None
        offset = float(np.median(latencies))
        return offset if abs(offset) * 1e9 > OTHER_TIME_BASE_NS else None

    @property
    def navigable(self) -> bool:
        """Whether ``read_mission`` would accept these bags with this mapping."""
        return not self.report.failures

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict of everything above."""
        return {
            "paths": [str(p) for p in self.paths],
            "storage": self.storage,
            "start_ns": self.start_ns,
            "end_ns": self.end_ns,
            "duration_s": self.duration_s,
            "message_count": self.message_count,
            "header_clock_offset_s": self.header_clock_offset_s,
            "navigable": self.navigable,
            "mapping_from": self.mapping_from,
            "mapping": {role: spec.topic for role, spec in self.mapping.items()},
            "topics": [t.to_json() for t in self.topics],
            "validation": self.report.to_json(),
            "suggested_toml": self.suggested_toml,
            "passed_over": self.passed_over,
            "dvl_mounting": None if self.dvl_mounting is None else self.dvl_mounting.to_json(),
        }


def inspect_bags(
    paths: Sequence[Path], *, config: Config | None = None, msg_dir: Path | None = None
) -> InspectionResult:
    """Describe ``paths`` (one mission) and validate its navigation topics."""
    bag_paths = tuple(Path(p) for p in paths)
    conversion = Conversion.from_config(config) if config is not None else Conversion()
    with open_bags(bag_paths, msg_dir=msg_dir) as bags:
        infos = bags.topics()
        suggestion = suggest_topics(
            infos,
            source=bags.label,
            thruster_count=conversion.thruster_count,
            probe=topic_probe(bags, conversion),
        )
        if config is not None and config.topics:
            mapping, mapping_from = dict(config.topics), "config"
        else:
            mapping, mapping_from = suggestion.topics, "detected"
        ingested = ingest(bags, with_implicit_ahrs(mapping), conversion)
        report = ingested.report.with_findings(
            check_gyro_against_field(ingested.streams, mapping, conversion)
        )
        fit, mounting_findings = _mounting(ingested.streams, mapping, report, config)
        report = report.with_findings(mounting_findings)
        roles = {name: role for role, spec in mapping.items() for name in _topic_names(spec)}
        duration_s = max(0, bags.end_ns - bags.start_ns) * 1e-9
        topics = tuple(
            BagTopic(
                topic=i.topic,
                msgtype=i.msgtype,
                count=i.count,
                mean_rate_hz=(i.count - 1) / duration_s if duration_s > 0 and i.count > 1 else 0.0,
                role=roles.get(i.topic),
            )
            for i in infos.values()
        )
        return InspectionResult(
            paths=bag_paths,
            storage=bags.storage,
            start_ns=bags.start_ns,
            end_ns=bags.end_ns,
            message_count=bags.message_count,
            topics=topics,
            mapping=mapping,
            mapping_from=mapping_from,
            report=report,
            suggested_toml=suggestion_toml(suggestion),
            passed_over=suggestion.passed_over,
            dvl_mounting=fit,
            suggestion=suggestion,
        )


def _mounting(
    streams: dict[str, Stream],
    mapping: dict[str, TopicSpec],
    report: ValidationReport,
    config: Config | None,
) -> tuple[MountingFit | None, tuple[Finding, ...]]:
    """The DVL mounting fitted from the data, and its finding against the configured one."""
    imu, dvl = streams.get(Role.IMU.value), streams.get(Role.DVL.value)
    if not isinstance(imu, ImuSamples) or not isinstance(dvl, DvlSamples):
        return None, ()
    if any(f.role == Role.IMU.value for f in report.failures):
        return None, ()  # an IMU in the wrong unit or convention cannot be fitted with
    sensors = config.sensors if config is not None else None
    imu_mounting = sensors.imu.mounting if sensors is not None else Mounting()
    dvl_mounting = sensors.dvl.mounting if sensors is not None and sensors.dvl else Mounting()
    fit = fit_dvl_mounting(
        imu,
        dvl,
        R_b_imu=imu_mounting.R_b_s,
        t_b_imu=imu_mounting.t_b_s,
        t_b_dvl=dvl_mounting.t_b_s,
        noise=_noise_model(sensors),
        configured=dvl_mounting.R_b_s,
        depth=_depth_input(streams, report, config),
    )
    findings = Findings()
    report_mounting(fit, dvl_mounting, findings, topic=mapping[Role.DVL.value].topic)
    return fit, tuple(findings.items)


def _noise_model(sensors: Sensors | None) -> NoiseModel:
    """The configured IMU's and DVL's errors for the mounting fit (unconfigured: a
    consumer-grade IMU, a DVL of 1 cm/s)."""
    if sensors is None:
        return UNKNOWN_SENSORS
    return NoiseModel.of(sensors.imu, sensors.dvl.noise_sigma if sensors.dvl else None)


#: The depth noise taken for a pressure sensor not configured, m (50 Pa in water).
UNCONFIGURED_DEPTH_SIGMA_M = 0.005


def _depth_input(
    streams: dict[str, Stream], report: ValidationReport, config: Config | None
) -> DepthInput | None:
    """The depth stream for the mounting fit's depth-rate equations, with the configured
    lever arm and noise (unconfigured: none and :data:`UNCONFIGURED_DEPTH_SIGMA_M`); None
    without depth, or with a depth finding that fails (a wrong unit would read the vertical
    velocity wrong, and the DVL's pitch with it)."""
    depth = streams.get(Role.DEPTH.value)
    if not isinstance(depth, DepthSamples):
        return None
    if any(f.role == Role.DEPTH.value for f in report.failures):
        return None
    spec = config.sensors.depth if config is not None else None
    if spec is None or config is None:
        return DepthInput(depth, np.zeros(3), UNCONFIGURED_DEPTH_SIGMA_M)
    return DepthInput(depth, spec.mounting.t_b_s, spec.depth_sigma(config.vehicle.gravity))


def _topic_names(spec: TopicSpec) -> list[str]:
    names = spec.options.get("topics")
    return [str(n) for n in names] if isinstance(names, list) else [spec.topic]
