"""The configuration of a magnetometer calibration: a whole configuration, or just the
magnetometer.

A calibration dance is often recorded with the magnetometer alone, and its configuration
then holds only ``[sensors.magnetometer]`` and ``[topics.magnetometer]`` (and, when the
IMU was recorded too, ``[sensors.imu]`` and ``[topics.imu]``). A file with a ``[vehicle]``
is read as a whole configuration (:func:`smoother.config.loader.config_from_dict`).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from smoother.config.loader import config_from_dict, parse_imu, parse_magnetometer
from smoother.config.model import Config, ImuSpec, MagSpec, TopicSpec
from smoother.config.tables import Table
from smoother.config.topics import parse_topics
from smoother.errors import ConfigError
from smoother.roles import Role


@dataclass(frozen=True)
class MagnetometerConfig:
    """The magnetometer, its topic (and the IMU's), the IMU when configured, the whole
    configuration when the file is one, and the parsed TOML document."""

    source: Path
    mag: MagSpec
    topics: dict[str, TopicSpec]
    imu: ImuSpec | None
    complete: Config | None
    document: dict[str, Any] = field(repr=False)


def load_magnetometer_config(path: Path) -> MagnetometerConfig:
    """Read ``path`` (module docstring); a one-line ConfigError names what is missing."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as err:
        raise ConfigError(f"{path}: no such configuration file: check the --config path") from err
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"{path}: cannot read the configuration file: {err}") from err
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: not valid TOML: {err}") from err
    source = str(path)
    if "vehicle" in data:
        config = config_from_dict(data, source=source, path=path)
        if config.sensors.mag is None or Role.MAGNETOMETER.value not in config.topics:
            raise ConfigError(
                f"{path}: a magnetometer calibration needs [sensors.magnetometer] and "
                "[topics.magnetometer]"
            )
        return MagnetometerConfig(
            source=path,
            mag=config.sensors.mag,
            topics=config.topics,
            imu=config.sensors.imu,
            complete=config,
            document=data,
        )
    root = Table(data, "", source)
    sensors = root.table("sensors")
    mag = parse_magnetometer(sensors.table("magnetometer"))
    imu_table = sensors.optional_table("imu")
    if "topics" not in data:
        raise root.error("topics", "missing: give [topics.magnetometer] (topic = ...)")
    topics = parse_topics(data["topics"], source, required=Role.MAGNETOMETER)
    return MagnetometerConfig(
        source=path,
        mag=mag,
        topics=topics,
        imu=None if imu_table is None else parse_imu(imu_table),
        complete=None,
        document=data,
    )
