"""``calibrate_magnetometer``: a recording that turns the magnetometer -> its calibrated iron
(:mod:`smoother.identify.magnetometer`) and, when the recording has the IMU and turns it
about more than one axis, its misalignment to the IMU (:mod:`smoother.identify.mag_alignment`),
written into the configuration (:func:`calibrated_toml`).
"""

from __future__ import annotations

import copy
import datetime as dt
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from smoother.bag.adapters import Conversion
from smoother.bag.mission import read_magnetometer
from smoother.config.loader import config_to_toml_dict
from smoother.config.magnetometer import MagnetometerConfig
from smoother.config.model import MagSpec, Mounting
from smoother.errors import OutputError
from smoother.identify.mag_alignment import Misalignment, fit_misalignment
from smoother.identify.magnetometer import IronCalibration, IronModel, calibrate_iron
from smoother.identify.toml_text import commented_toml
from smoother.output import write_text_atomic
from smoother.roles import Role
from smoother.rotations import R_to_rpy

_TABLE = "sensors.magnetometer"


@dataclass(frozen=True)
class MagnetometerCalibration:
    """The iron, the misalignment (``None``: no IMU in the recording, or a one-axis one),
    the calibrated magnetometer and where it came from."""

    config: MagnetometerConfig
    iron: IronCalibration
    misalignment: Misalignment | None
    mag: MagSpec
    source: str
    created_utc: str


def calibrate_magnetometer(
    paths: Sequence[Path], config: MagnetometerConfig
) -> MagnetometerCalibration:
    """Read the magnetometer (and the IMU) of ``paths`` and calibrate it (module docstring)."""
    mag = config.mag
    if config.complete is not None:
        conversion = Conversion.from_config(config.complete)
    else:
        rates = {Role.MAGNETOMETER.value: mag.rate_hz}
        if config.imu is not None:
            rates[Role.IMU.value] = config.imu.rate_hz
        conversion = Conversion(
            nominal_rate_hz=rates,
            R_b_mag=mag.mounting.R_b_s,
            R_b_imu=mag.mounting.R_b_s if config.imu is None else config.imu.mounting.R_b_s,
            configured=True,
        )
    topics = (
        config.topics
        if config.imu is not None
        else {k: v for k, v in config.topics.items() if k != Role.IMU.value}
    )
    recording = read_magnetometer(paths, topics, conversion)
    iron = calibrate_iron(recording.mag.m_mag, mag)
    calibrated = iron.spec(mag)
    misalignment = None
    if (
        recording.imu is not None
        and config.imu is not None
        and iron.model is not IronModel.HORIZONTAL
    ):
        field = (recording.mag.m_mag - iron.hard_iron) @ np.linalg.inv(iron.soft_iron).T
        misalignment = fit_misalignment(
            recording.mag.t_ns,
            field,
            recording.imu,
            R_b_imu=config.imu.mounting.R_b_s,
            R_b_mag=mag.mounting.R_b_s,
        )
    if misalignment is not None and misalignment.determined:
        rotated = Mounting(misalignment.R_b_mag(mag.mounting.R_b_s), mag.mounting.t_b_s)
        calibrated = replace(calibrated, mounting=rotated)
    return MagnetometerCalibration(
        config=config,
        iron=iron,
        misalignment=misalignment,
        mag=calibrated,
        source=recording.source,
        created_utc=dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
    )


def calibrated_toml(result: MagnetometerCalibration) -> str:
    """The configuration with the calibrated magnetometer: the whole configuration when the
    input was one (:func:`smoother.config.loader.config_to_toml_dict`), else the input's
    tables with the magnetometer's iron (and mounting) replaced."""
    config = result.config
    if config.complete is not None:
        sensors = replace(config.complete.sensors, mag=result.mag)
        document = config_to_toml_dict(replace(config.complete, sensors=sensors))
    else:
        document = copy.deepcopy(config.document)
        table: dict[str, Any] = document["sensors"]["magnetometer"]
        table["hard_iron"] = {"value": result.mag.hard_iron.tolist(), "unit": "T"}
        table["soft_iron"] = result.mag.soft_iron.tolist()
        if result.mag.mounting is not config.mag.mounting:
            table["mounting"] = {
                "rpy_deg": np.rad2deg(R_to_rpy(result.mag.mounting.R_b_s)).tolist(),
                "t_b": result.mag.mounting.t_b_s.tolist(),
            }
    iron = result.iron
    header = [
        f"magnetometer calibrated by `hydronav calibrate magnetometer` on {result.created_utc}",
        f"from {result.source}: {iron.model.value}, coverage {100.0 * iron.coverage:.0f} % of "
        f"the sphere, {iron.norm_name} spread {100.0 * iron.spread_before:.2f} % -> "
        f"{100.0 * iron.spread_after:.2f} %",
        "",
    ]
    comments = {
        (_TABLE, "hard_iron"): [
            f"{iron.model.value}; 1-sigma (nT): "
            + ", ".join(f"{1e9 * s:.2g}" for s in iron.hard_iron_sigma)
            + " (0: as configured)"
        ],
        (_TABLE, "soft_iron"): [
            "1-sigma of the rows: "
            + "; ".join(", ".join(f"{s:.2g}" for s in row) for row in iron.soft_iron_sigma)
        ],
    }
    if result.misalignment is not None and result.misalignment.determined:
        comments[(f"{_TABLE}.mounting", "rpy_deg")] = [
            "rotated by the misalignment to the IMU fitted from the gyro, 1-sigma (deg): "
            + ", ".join(f"{np.rad2deg(s):.3f}" for s in result.misalignment.sigma)
        ]
    return commented_toml(document, header=header, comments=comments)


def write_calibrated(path: Path, result: MagnetometerCalibration) -> None:
    """Write :func:`calibrated_toml` to ``path`` atomically."""
    try:
        write_text_atomic(path, calibrated_toml(result))
    except OSError as err:
        raise OutputError(f"cannot write {path}: {err.strerror}") from err
