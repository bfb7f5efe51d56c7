"""Configuration loading: the shipped vehicles, round trips, and one-line errors."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w
from click.testing import CliRunner

from smoother.cli import main
from smoother.config import Config, config_to_toml_dict, load_config, parse_config
from smoother.config.packaged import packaged_vehicle_names, packaged_vehicle_path
from smoother.errors import ConfigError

FALCON = packaged_vehicle_path("falcon")


def falcon_document() -> dict[str, Any]:
    return tomllib.loads(FALCON.read_text(encoding="utf-8"))


def parse(document: dict[str, Any]) -> Config:
    return parse_config(tomli_w.dumps(document), source="test.toml")


def test_packaged_vehicles_load() -> None:
    assert {"falcon", "bluerov2-heavy"} <= set(packaged_vehicle_names())
    for name in packaged_vehicle_names():
        config = load_config(packaged_vehicle_path(name))
        assert config.vehicle.name == name
        for thruster in config.vehicle.thrusters:
            assert math.isclose(float(np.linalg.norm(thruster.direction_b)), 1.0, abs_tol=1e-9)


def test_falcon_thrust_curve_gives_127_newton_at_90_percent() -> None:
    thruster = load_config(FALCON).vehicle.thrusters[0]
    u = thruster.saturation_input
    force = sum(c * u**k for k, c in enumerate(thruster.force_coefficients, start=1))
    assert u == 90.0
    assert force == pytest.approx(127.0, abs=0.1)


def test_falcon_is_neutral_and_noise_is_converted_to_si() -> None:
    config = load_config(FALCON)
    assert config.vehicle.buoyancy == pytest.approx(config.vehicle.weight)
    imu = config.sensors.imu
    assert imu.gyro_noise_density == pytest.approx(math.radians(0.01))
    assert imu.gyro_sigma == pytest.approx(math.radians(0.01) * 10.0)
    assert imu.accel_noise_density == pytest.approx(60e-6 * 9.80665)
    assert config.sensors.mag is not None
    np.testing.assert_allclose(config.sensors.mag.field_n, [15661e-9, 1103e-9, 47978e-9])


def test_round_trip_through_toml_dict() -> None:
    config = load_config(FALCON)
    again = parse(config_to_toml_dict(config))
    np.testing.assert_allclose(again.vehicle.added_mass, config.vehicle.added_mass)
    for a, b in zip(again.vehicle.thrusters, config.vehicle.thrusters, strict=True):
        assert (a.name, a.force_coefficients, a.saturation_input) == (
            b.name,
            b.force_coefficients,
            b.saturation_input,
        )
        np.testing.assert_allclose(a.position_b, b.position_b)
        np.testing.assert_allclose(a.direction_b, b.direction_b)
    assert again.sensors.imu.gyro_noise_density == pytest.approx(
        config.sensors.imu.gyro_noise_density
    )
    assert again.sensors.dvl is not None and config.sensors.dvl is not None
    np.testing.assert_allclose(
        again.sensors.dvl.mounting.R_b_s, config.sensors.dvl.mounting.R_b_s, atol=1e-12
    )


def _error(document: dict[str, Any]) -> str:
    with pytest.raises(ConfigError) as info:
        parse(document)
    message = str(info.value)
    assert "\n" not in message
    return message


def test_negative_mass_names_the_key() -> None:
    doc = falcon_document()
    doc["vehicle"]["mass"] = -3.0
    assert "vehicle.mass" in _error(doc)


def test_missing_key_names_the_key() -> None:
    doc = falcon_document()
    del doc["vehicle"]["displaced_volume"]
    message = _error(doc)
    assert "vehicle.displaced_volume" in message and "missing" in message


def test_non_unit_thruster_direction() -> None:
    doc = falcon_document()
    doc["vehicle"]["thrusters"][2]["direction_b"] = [0.5, 0.5, 0.0]
    message = _error(doc)
    assert "vehicle.thrusters[2].direction_b" in message and "unit vector" in message


def test_misspelt_key_gets_a_suggestion() -> None:
    doc = falcon_document()
    doc["sensors"]["imu"]["gyro_nosie"] = doc["sensors"]["imu"].pop("gyro_noise")
    message = _error(doc)
    assert "gyro_nosie" in message


def test_noise_must_say_density_or_sigma_and_a_known_unit() -> None:
    doc = falcon_document()
    doc["sensors"]["imu"]["gyro_noise"] = {"density": 0.01, "sigma": 0.1, "unit": "deg/s"}
    assert "exactly one" in _error(doc)
    doc = falcon_document()
    doc["sensors"]["imu"]["gyro_noise"] = {"density": 0.01, "unit": "furlong"}
    assert "furlong" in _error(doc)
    doc = falcon_document()
    doc["sensors"]["dvl"]["noise"] = {"density": 0.01, "unit": "m/s"}
    assert "sigma" in _error(doc)


def test_sigma_given_for_imu_is_converted_with_its_rate() -> None:
    doc = falcon_document()
    doc["sensors"]["imu"]["gyro_noise"] = {"sigma": 0.1, "unit": "deg/s"}
    config = parse(doc)
    assert config.sensors.imu.gyro_noise_density == pytest.approx(math.radians(0.1) / 10.0)


def test_malformed_toml(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("[vehicle\nmass = 3", encoding="utf-8")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(path)


def test_check_config_command(tmp_path: Path) -> None:
    runner = CliRunner()
    ok = runner.invoke(main, ["check-config", str(FALCON)])
    assert ok.exit_code == 0, ok.output
    assert "valid" in ok.output
    missing = runner.invoke(main, ["check-config", str(tmp_path / "nope.toml")])
    assert missing.exit_code == 1
    assert missing.output.strip().count("\n") == 0
    assert "no such configuration file" in missing.output
