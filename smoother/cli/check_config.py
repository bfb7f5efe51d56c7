"""``hydronav check-config``: validate a configuration and show what it says."""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np
from rich.console import Console
from rich.table import Table as RichTable

from smoother.config.loader import load_config
from smoother.config.model import AhrsSpec, DepthSpec, DvlSpec, ImuSpec, MagSpec
from smoother.config.tuning import TUNING_TABLES


@click.command("check-config")
@click.argument("config_path", type=click.Path(path_type=Path))
def check_config(config_path: Path) -> None:
    """Validate CONFIG_PATH and print the vehicle, sensors, topics and tuning it defines."""
    config = load_config(config_path)
    console = Console()
    v = config.vehicle
    console.print(
        f"[bold]{v.name}[/]: mass {v.mass:g} kg, W {v.weight:.1f} N, B {v.buoyancy:.1f} N, "
        f"{len(v.thrusters)} thrusters" + (f", {len(v.fins)} fins" if v.fins else "")
    )
    table = RichTable("sensor", "rate (Hz)", "lever arm t_b (m)", "noise")
    s = config.sensors
    rows: list[tuple[str, ImuSpec | MagSpec | DvlSpec | DepthSpec | AhrsSpec, str]] = [
        (
            "imu",
            s.imu,
            f"gyro {s.imu.gyro_sigma:.2e} rad/s, accel {s.imu.accel_sigma:.2e} m/s^2 per sample",
        )
    ]
    if s.mag is not None:
        rows.append(("magnetometer", s.mag, f"{s.mag.noise_sigma * 1e9:.0f} nT"))
    if s.dvl is not None:
        rows.append(("dvl", s.dvl, f"{s.dvl.noise_sigma:.3f} m/s"))
    if s.depth is not None:
        depth_noise = (
            f"{s.depth.noise_sigma:.0f} Pa ({s.depth.depth_sigma(v.gravity) * 1e3:.1f} mm)"
        )
        rows.append(("depth", s.depth, depth_noise))
    if s.ahrs is not None:
        ahrs_noise = (
            f"roll/pitch {np.degrees(s.ahrs.roll_pitch_sigma):.2f} deg, heading "
            f"{np.degrees(s.ahrs.heading_sigma):.2f} deg ({s.ahrs.factor.value}"
            + (", heading bias estimated)" if s.ahrs.heading_bias else ")")
        )
        rows.append(("ahrs", s.ahrs, ahrs_noise))
    for name, sensor, noise in rows:
        t_b_s = np.array2string(sensor.mounting.t_b_s, precision=3)
        table.add_row(name, f"{sensor.rate_hz:g}", t_b_s, noise)
    console.print(table)
    console.print(f"heading source: {s.heading_source.value}")
    for role, spec in config.topics.items():
        console.print(
            f"topic {role}: {spec.topic} ({spec.msgtype or 'any type'}, {spec.convention.value})"
        )
    for name in TUNING_TABLES:
        for key, value in config.tuning.of(name).items():
            console.print(f"tuning [{name}] {key} = {value}", markup=False, highlight=False)
    console.print(f"[green]{config_path}: valid[/]")
