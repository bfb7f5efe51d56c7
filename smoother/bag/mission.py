"""``read_mission``: bags + configuration -> validated :class:`SensorData`.

The configuration's ``[topics]`` say which topic feeds which role;
``[sensors]`` and the vehicle give the constants of the conversions (water
density and atmospheric pressure for depth, gravity, the thruster count).
Every finding whose decision is ``fail`` stops the mission with a
:class:`~smoother.errors.BagError` (or :class:`~smoother.errors.ConfigError`)
of one line; the other findings are in :attr:`Mission.report`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

from smoother.bag.adapters import Conversion
from smoother.bag.adapters.orientation import with_implicit_ahrs
from smoother.bag.findings import Check, Decision, ValidationReport
from smoother.bag.gyro_unit import check_gyro_against_field
from smoother.bag.ingest import ProgressCallback, ingest
from smoother.bag.reader import open_bags
from smoother.config.model import Config, TopicSpec
from smoother.errors import BagError, ConfigError
from smoother.roles import Role
from smoother.streams import (
    AttitudeSamples,
    DepthSamples,
    DvlSamples,
    FinAngles,
    ImuSamples,
    MagSamples,
    SensorData,
    ThrusterInputs,
)


@dataclass(frozen=True)
class Mission:
    """One mission read from bags: validated data, the validation report, the bag paths."""

    data: SensorData
    report: ValidationReport
    paths: tuple[Path, ...]


def read_mission(
    paths: Sequence[Path],
    config: Config,
    *,
    msg_dir: Path | None = None,
    progress: ProgressCallback | None = None,
) -> Mission:
    """Read the navigation topics of ``paths`` (one mission, possibly split) as ``config`` says.

    ``msg_dir`` holds ``<package>/msg/<Name>.msg`` definitions of custom types the
    bags lack. ``progress(done, total)`` is called as messages are read.
    Raises :class:`BagError` for unreadable bags and ``fail`` findings (no IMU,
    a missing type definition, an impossible unit, ...), :class:`ConfigError`
    when the configuration has no ``[topics]``.
    """
    bag_paths = tuple(Path(p) for p in paths)
    if not config.topics:
        where = config.source or "the configuration"
        raise ConfigError(
            f"{where}: no [topics] section: run `hydronav inspect BAG --suggest-config` and "
            "add its output to the configuration"
        )
    conversion = Conversion.from_config(config)
    topics = with_implicit_ahrs(config.topics)
    with open_bags(bag_paths, msg_dir=msg_dir) as bags:
        result = ingest(bags, topics, conversion, progress=progress)
        label = bags.label
    report = result.report.with_findings(
        check_gyro_against_field(result.streams, config.topics, conversion)
    )
    failures = report.failures
    if failures:
        more = f" (and {len(failures) - 1} more problems)" if len(failures) > 1 else ""
        raise BagError(f"{failures[0].message}{more}")
    streams = result.streams
    imu = streams[Role.IMU.value]
    if not isinstance(imu, ImuSamples):  # the IMU role only ever holds ImuSamples
        raise BagError(f"{label}: the IMU stream could not be read")
    notes = tuple(
        f.message
        for f in report.findings
        if f.decision in (Decision.REPAIR, Decision.DROP, Decision.FLAG)
    )
    data = SensorData(
        imu=imu,
        mag=_typed(streams.get(Role.MAGNETOMETER.value), MagSamples),
        dvl=_typed(streams.get(Role.DVL.value), DvlSamples),
        depth=_typed(streams.get(Role.DEPTH.value), DepthSamples),
        thrusters=_typed(streams.get(Role.THRUSTERS.value), ThrusterInputs),
        source=label,
        notes=notes,
        ahrs=_typed(streams.get(Role.AHRS.value), AttitudeSamples),
        fins=_typed(streams.get(Role.FINS.value), FinAngles),
    )
    return Mission(data=data, report=report, paths=bag_paths)


T = TypeVar("T")


def _typed(stream: object, kind: type[T]) -> T | None:
    return stream if isinstance(stream, kind) else None


@dataclass(frozen=True)
class MagnetometerRecording:
    """The magnetometer samples of a recording, and its IMU samples when it has them."""

    mag: MagSamples
    imu: ImuSamples | None
    source: str


def read_magnetometer(
    paths: Sequence[Path],
    topics: dict[str, TopicSpec],
    conversion: Conversion,
    *,
    msg_dir: Path | None = None,
) -> MagnetometerRecording:
    """Read the ``[topics.magnetometer]`` (and ``[topics.imu]``, when configured) of ``paths``.

    A recording of the magnetometer alone is fine (a calibration dance); every other
    ``fail`` finding is a :class:`BagError`, as in :func:`read_mission`.
    """
    wanted = {r.value: topics[r.value] for r in (Role.MAGNETOMETER, Role.IMU) if r.value in topics}
    with open_bags(tuple(Path(p) for p in paths), msg_dir=msg_dir) as bags:
        result = ingest(bags, wanted, conversion)
        label = bags.label
    failures = [
        f
        for f in result.report.failures
        if not (f.check is Check.MISSING_TOPIC and f.role == Role.IMU.value)
    ]
    if failures:
        more = f" (and {len(failures) - 1} more problems)" if len(failures) > 1 else ""
        raise BagError(f"{failures[0].message}{more}")
    mag = _typed(result.streams.get(Role.MAGNETOMETER.value), MagSamples)
    if mag is None or len(mag) == 0:
        raise BagError(f"{label}: no magnetometer samples on [topics.magnetometer]")
    imu = _typed(result.streams.get(Role.IMU.value), ImuSamples)
    return MagnetometerRecording(mag=mag, imu=imu, source=label)
