"""``hydronav check-config``: validate a configuration and show what it says."""

from __future__ import annotations

import json
from typing import Any

import click
import numpy as np

from smoother.config.loader import load_config
from smoother.config.model import AhrsSpec, Config, DepthSpec, DvlSpec, ImuSpec, MagSpec
from smoother.config.packaged import config_or_vehicle, packaged_vehicles_line
from smoother.config.tuning import TUNING_TABLES


@click.command(
    "check-config",
    help="Validate CONFIG (a TOML file, or a packaged vehicle: "
    f"{packaged_vehicles_line()}) and print the vehicle, sensors, topics and tuning it "
    "defines.",
)
@click.argument("config_name", metavar="CONFIG")
@click.option("--json", "as_json", is_flag=True, help="Print what it defines as JSON.")
def check_config(config_name: str, as_json: bool) -> None:
    """Validate CONFIG and print what it defines."""
    path = config_or_vehicle(config_name)
    config = load_config(path)
    described = describe(config)
    if as_json:
        click.echo(json.dumps({"config": str(path), "valid": True, **described}, indent=2))
        return
    _print(described, str(path))


def describe(config: Config) -> dict[str, Any]:
    """The vehicle, sensor rows, topics and tuning of ``config`` as JSON-ready values."""
    v = config.vehicle
    s = config.sensors
    sensors: list[tuple[str, ImuSpec | MagSpec | DvlSpec | DepthSpec | AhrsSpec, str]] = [
        (
            "imu",
            s.imu,
            f"gyro {s.imu.gyro_sigma:.2e} rad/s, accel {s.imu.accel_sigma:.2e} m/s^2 per sample",
        )
    ]
    if s.mag is not None:
        sensors.append(("magnetometer", s.mag, f"{s.mag.noise_sigma * 1e9:.0f} nT"))
    if s.dvl is not None:
        sensors.append(("dvl", s.dvl, f"{s.dvl.noise_sigma:.3f} m/s"))
    if s.depth is not None:
        noise = f"{s.depth.noise_sigma:.0f} Pa ({s.depth.depth_sigma(v.gravity) * 1e3:.1f} mm)"
        sensors.append(("depth", s.depth, noise))
    if s.ahrs is not None:
        noise = (
            f"roll/pitch {np.degrees(s.ahrs.roll_pitch_sigma):.2f} deg, heading "
            f"{np.degrees(s.ahrs.heading_sigma):.2f} deg ({s.ahrs.factor.value}"
            + (", heading bias estimated)" if s.ahrs.heading_bias else ")")
        )
        sensors.append(("ahrs", s.ahrs, noise))
    return {
        "vehicle": {
            "name": v.name,
            "mass_kg": v.mass,
            "weight_n": v.weight,
            "buoyancy_n": v.buoyancy,
            "thrusters": len(v.thrusters),
            "fins": len(v.fins),
        },
        "sensors": [
            {
                "sensor": name,
                "rate_hz": spec.rate_hz,
                "t_b_m": spec.mounting.t_b_s.tolist(),
                "noise": noise,
            }
            for name, spec, noise in sensors
        ],
        "heading_source": s.heading_source.value,
        "topics": {
            role: {
                "topic": spec.topic,
                "type": spec.msgtype,
                "convention": spec.convention.value,
            }
            for role, spec in config.topics.items()
        },
        "tuning": {name: dict(config.tuning.of(name)) for name in TUNING_TABLES},
    }


def _print(described: dict[str, Any], source: str) -> None:
    from rich.markup import escape
    from rich.table import Table

    from smoother.cli.options import stdout_console

    console = stdout_console()
    v = described["vehicle"]
    console.print(
        f"[bold]{escape(v['name'])}[/]: mass {v['mass_kg']:g} kg, W {v['weight_n']:.1f} N, "
        f"B {v['buoyancy_n']:.1f} N, {v['thrusters']} thrusters"
        + (f", {v['fins']} fins" if v["fins"] else "")
    )
    table = Table("sensor", "rate (Hz)", "lever arm t_b (m)", "noise")
    for row in described["sensors"]:
        t_b = "[" + " ".join(f"{x:.3f}" for x in row["t_b_m"]) + "]"
        table.add_row(row["sensor"], f"{row['rate_hz']:g}", t_b, row["noise"])
    console.print(table)
    console.print(f"heading source: {described['heading_source']}", markup=False)
    for role, spec in described["topics"].items():
        console.print(
            f"topic {role}: {spec['topic']} ({spec['type'] or 'any type'}, {spec['convention']})",
            markup=False,
            highlight=False,
        )
    for name, values in described["tuning"].items():
        for key, value in values.items():
            console.print(f"tuning [{name}] {key} = {value}", markup=False, highlight=False)
    console.print(f"[green]{escape(source)}: valid[/]")
