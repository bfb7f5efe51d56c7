"""``hydronav init``: a configuration from the bag alone that loads, is commented, applies the
inspection's fixes, and navigates as the shipped configuration does."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from smoother.bag.starter import starter_config
from smoother.cli import main
from smoother.config.loader import load_config
from smoother.simulate.options import Quirks
from smoother.simulate.recording import write_mission
from tests.bag.accuracy import horizontal_rms_m

SEED = 4
DURATION_S = 60.0


@pytest.fixture(scope="module")
def clean(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("clean") / "sim"
    write_mission(folder, "lake-transect", seed=SEED, duration_s=DURATION_S)
    return folder


def test_init_from_a_packaged_vehicle_navigates_as_the_shipped_config(
    clean: Path, tmp_path: Path
) -> None:
    path = tmp_path / "init.toml"
    runner = CliRunner()
    result = runner.invoke(
        main, ["init", str(clean / "mission"), "--vehicle", "falcon", "-o", str(path)]
    )
    assert result.exit_code == 0, result.output
    text = path.read_text()
    assert "# MTi-100 datasheet" in text  # the template's comments
    assert "Hz, measured on /dvl/twist" in text
    assert "[topics.thrusters]" in text and "\n# [topics.thrusters]" not in text
    checked = runner.invoke(main, ["check-config", str(path)])
    assert checked.exit_code == 0, checked.output
    shipped = horizontal_rms_m(clean, clean / "config.toml", tmp_path / "shipped")
    started = horizontal_rms_m(clean, path, tmp_path / "started")
    assert started <= 1.5 * shipped + 0.02, (started, shipped)
    again = runner.invoke(
        main, ["init", str(clean / "mission"), "--vehicle", "falcon", "-o", str(path)]
    )
    assert again.exit_code == 1 and "exists" in again.output


def test_init_without_a_vehicle_explains_every_key_and_leaves_the_model_out(
    clean: Path, tmp_path: Path
) -> None:
    starter = starter_config([clean / "mission"])
    document = tomllib.loads(starter.text)
    assert document["vehicle"]["name"] == "my-vehicle"
    assert "thrusters" not in document["topics"]
    assert "\n# [topics.thrusters]\n" in starter.text
    assert any("declination" in note for note in starter.notes)
    field = document["sensors"]["magnetometer"]["field_n"]["value"]
    true_field = load_config(clean / "config.toml").sensors.mag
    assert true_field is not None
    horizontal, down = np.hypot(*true_field.field_n[:2]) * 1e9, true_field.field_n[2] * 1e9
    assert abs(field[0] - horizontal) < 0.02 * horizontal
    assert abs(field[2] - down) < 0.02 * down
    lines = starter.text.splitlines()
    for k, line in enumerate(lines):  # every vehicle and sensor key is explained
        if line.startswith(("mass", "inertia_cg", "added_mass", "linear_damping", "gyro_noise")):
            assert "#" in line or lines[k - 1].startswith("#"), line
    path = tmp_path / "generic.toml"
    path.write_text(starter.text)
    load_config(path)
    assert horizontal_rms_m(clean, path, tmp_path / "generic") < 2.0


def test_init_applies_the_unit_and_mounting_findings(tmp_path: Path) -> None:
    folder = tmp_path / "quirky"
    quirks = Quirks(gyro_unit="deg/s", dvl_rotation_rpy_deg=(0.0, 0.0, 180.0))
    write_mission(folder, "lake-transect", seed=SEED, duration_s=DURATION_S, quirks=quirks)
    starter = starter_config([folder / "mission"], vehicle="falcon")
    document = tomllib.loads(starter.text)
    assert document["topics"]["imu"]["gyro_unit"] == "deg/s"
    assert document["sensors"]["dvl"]["mounting"]["rpy_deg"] == [0.0, 0.0, -135.0]
    assert "rpy_deg from the data (hydronav inspect)" in starter.text
    assert not starter.inspection.report.failures
    assert not starter.notes


def test_init_without_a_vehicle_on_a_fin_steered_vehicles_recording(tmp_path: Path) -> None:
    """A recording with thruster and fin inputs (the REMUS-100 class vehicle flying the
    survey): the generic configuration leaves the model's inputs out and loads."""
    from smoother.config.packaged import packaged_vehicle_path

    folder = tmp_path / "sim"
    remus = load_config(packaged_vehicle_path("remus100"))
    write_mission(folder, "survey", seed=SEED, duration_s=30.0, config=remus)
    starter = starter_config([folder / "mission"])
    document = tomllib.loads(starter.text)
    assert "thrusters" not in document["topics"] and "fins" not in document["topics"]
    assert "\n# [topics.thrusters]\n" in starter.text and "\n# [topics.fins]\n" in starter.text
    assert not any("fin" in note for note in starter.notes)  # left out, nothing to check
    path = tmp_path / "generic.toml"
    path.write_text(starter.text)
    load_config(path)
    shipped = starter_config([folder / "mission"], vehicle="remus100")  # the fins proposed
    assert tomllib.loads(shipped.text)["topics"]["fins"]["topic"] == "/fins/input"
    path.write_text(shipped.text)
    assert len(load_config(path).vehicle.fins) == 4
