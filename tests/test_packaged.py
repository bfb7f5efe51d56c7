"""The packaged vehicles: found as package data, named by check-config and simulate."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from smoother.cli import main
from smoother.config.packaged import (
    config_or_vehicle,
    packaged_vehicle_names,
    packaged_vehicle_path,
)
from smoother.errors import ConfigError


def test_packaged_vehicles_are_package_data() -> None:
    names = packaged_vehicle_names()
    assert {"falcon", "bluerov2-heavy"} <= set(names)
    for name in names:
        path = packaged_vehicle_path(name)
        assert path.is_file()
        assert path.parent.parent.parent.name == "smoother"


def test_unknown_vehicle_lists_the_packaged_ones() -> None:
    with pytest.raises(ConfigError, match="falcon"):
        packaged_vehicle_path("orca")


def test_config_or_vehicle(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert config_or_vehicle("falcon") == packaged_vehicle_path("falcon")
    (tmp_path / "falcon").write_text("")  # a file of that name wins
    assert config_or_vehicle("falcon") == Path("falcon")
    assert config_or_vehicle("mine.toml") == Path("mine.toml")  # load_config names it
    with pytest.raises(ConfigError, match="bluerov2-heavy, falcon"):
        config_or_vehicle("orca")


def test_check_config_by_name_from_any_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    ok = runner.invoke(main, ["check-config", "falcon"])
    assert ok.exit_code == 0, ok.output
    assert "falcon.toml: valid" in ok.output
    listed = runner.invoke(main, ["check-config", "--help"])
    assert "bluerov2-heavy, falcon" in listed.output
    unknown = runner.invoke(main, ["check-config", "orca"])
    assert unknown.exit_code == 1
    assert unknown.output.count("\n") == 1
    assert "packaged: bluerov2-heavy, falcon" in unknown.output


def test_check_config_json() -> None:
    result = CliRunner().invoke(main, ["check-config", "bluerov2-heavy", "--json"])
    assert result.exit_code == 0, result.output
    document = json.loads(result.output)
    assert document["valid"] is True
    assert document["vehicle"]["name"] == "bluerov2-heavy"
    assert document["vehicle"]["thrusters"] == 8
    assert [s["sensor"] for s in document["sensors"]] == ["imu", "magnetometer", "dvl", "depth"]


def test_simulate_lists_and_takes_packaged_vehicles(tmp_path: Path) -> None:
    runner = CliRunner()
    assert "bluerov2-heavy, falcon" in runner.invoke(main, ["simulate", "--help"]).output
    both = runner.invoke(
        main,
        [
            *("simulate", "--scenario", "lake-transect", "--seed", "1"),
            *("--vehicle", "falcon", "--config", "x.toml", "-o", str(tmp_path / "s")),
        ],
    )
    assert both.exit_code == 2
    assert "either --config or --vehicle" in both.output
