"""``hydronav calibrate``: the commands close the loop with ``reconstruct``.

The identified configuration reconstructs a held-out mission without the DVL; a
magnetometer recording alone calibrates a magnetometer-only configuration in place; the
iron calibrated from a mission bag brings the smoother's heading closer to the truth.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from smoother.cli import main
from smoother.config.magnetometer import load_magnetometer_config
from smoother.estimate import read_trajectory_csv
from smoother.quaternions import yaw
from smoother.simulate.mag_dance import Iron, write_dance
from smoother.simulate.mission import default_config
from smoother.simulate.options import BagFormat
from smoother.simulate.recording import write_mission
from smoother.tum import read_tum

from .conftest import OFFSETS

pytestmark = pytest.mark.slow


def _run(*args: str) -> str:
    result = CliRunner().invoke(main, list(args))
    assert result.exit_code == 0, result.output
    return result.output


def test_calibrate_model_then_reconstruct_without_the_dvl(tmp_path: Path) -> None:
    train = write_mission(
        tmp_path / "train", "identification", seed=4, truth_offsets=OFFSETS, mismatch=False
    ).folder
    held = write_mission(
        tmp_path / "held",
        "lake-transect",
        seed=5,
        duration_s=60.0,
        truth_offsets=OFFSETS,
        mismatch=False,
    ).folder
    identified = tmp_path / "falcon-identified.toml"
    output = _run(
        "calibrate",
        "model",
        str(train / "mission"),
        "--config",
        str(train / "config.toml"),
        "--holdout",
        str(held / "mission"),
        "-o",
        str(identified),
        "-q",
    )
    assert "wrote" not in output  # -q: only warnings, on stderr
    assert identified.is_file() and identified.with_suffix(".html").is_file()
    assert "<h1>Identified model of falcon</h1>" in identified.with_suffix(".html").read_text()
    out = tmp_path / "no-dvl"
    _run(
        "reconstruct",
        str(held / "mission"),
        "--config",
        str(identified),
        "--no-dvl",
        "--no-report",
        "-q",
        "-o",
        str(out),
    )
    assert (out / "trajectory.csv").is_file()
    again = CliRunner().invoke(
        main,
        [
            "calibrate",
            "model",
            str(train / "mission"),
            "--config",
            str(identified),
            "-o",
            str(identified),
        ],
    )
    assert again.exit_code == 1 and "exists already" in again.output


def test_a_magnetometer_recording_alone_calibrates_its_configuration(tmp_path: Path) -> None:
    config = default_config()
    assert config.sensors.mag is not None
    field = float(np.linalg.norm(config.sensors.mag.field_n))
    iron = Iron.drawn(7, 0.5, 0.2, field)
    folder = tmp_path / "dance"
    write_dance(
        folder,
        "mag-dance",
        seed=7,
        config=config,
        iron=iron,
        duration_s=120.0,
        bag_format=BagFormat.ROS1,
    )
    cfg = folder / "config.toml"
    output = _run("calibrate", "magnetometer", str(folder / "mission.bag"), "--config", str(cfg))
    lines = output.splitlines()
    assert lines[0].startswith("magnetometer: hard and soft iron fitted (coverage")
    assert "field norm spread" in lines[1] and " % after" in lines[1]
    after = float(lines[1].split("%")[1].split(",")[1].strip())
    assert after <= 1.0
    calibrated = load_magnetometer_config(cfg)
    truth = json.loads((folder / "scenario.json").read_text())["magnetometer"]
    np.testing.assert_allclose(calibrated.mag.hard_iron, truth["hard_iron_T"], atol=0.002 * field)
    np.testing.assert_allclose(calibrated.mag.soft_iron, truth["soft_iron"], atol=0.003)
    assert "magnetometer calibrated by `hydronav calibrate magnetometer`" in cfg.read_text()


def test_the_iron_of_a_mission_bag_brings_the_heading_closer(tmp_path: Path) -> None:
    """The mag-calibration scenario's iron (about 500 nT, a few per cent): the smoother with
    the uncalibrated magnetometer is degrees off in heading."""
    mission = write_mission(tmp_path / "sim", "mag-calibration", seed=8, duration_s=180.0).folder
    bag, cfg = mission / "mission", mission / "config.toml"
    calibrated = tmp_path / "calibrated.toml"
    output = _run(
        "calibrate", "magnetometer", str(bag), "--config", str(cfg), "-o", str(calibrated)
    )
    assert "turns about one axis only" in output.splitlines()[0]
    truth = read_tum(mission / "truth.tum")
    errors = {}
    for name, path in (("configured", cfg), ("calibrated", calibrated)):
        out = tmp_path / name
        _run("reconstruct", str(bag), "--config", str(path), "--no-report", "-q", "-o", str(out))
        estimate = read_trajectory_csv(out / "trajectory.csv")
        at = np.searchsorted(truth.t_ns, estimate.t_ns).clip(0, len(truth.t_ns) - 1)
        difference = yaw(estimate.q_nb_wxyz) - yaw(truth.q_nb_wxyz[at])
        errors[name] = math.degrees(float(np.sqrt(np.mean(np.angle(np.exp(1j * difference)) ** 2))))
    assert errors["calibrated"] < 0.5 * errors["configured"], errors
