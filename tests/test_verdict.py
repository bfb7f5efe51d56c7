"""The verdict on a result against its own inputs: ``ok`` on clean data, ``failed`` with the
right cause on a recording with one convention wrong (the sample mission, altered the way
real drivers get it wrong), and through ``hydronav reconstruct --strict``."""

from __future__ import annotations

import dataclasses
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from click.testing import CliRunner

from smoother.bag import read_mission
from smoother.cli import main
from smoother.config.loader import load_config
from smoother.config.model import Config
from smoother.estimate import EstimatorOptions
from smoother.evaluation.verdict import Status, judge
from smoother.pipeline.registry import run_estimator
from smoother.rotations import rpy_to_R
from smoother.streams import SensorData

SAMPLE = Path(__file__).resolve().parents[1] / "data" / "sample" / "lake-transect"


@pytest.fixture(scope="module")
def sample() -> tuple[SensorData, Config]:
    config = load_config(SAMPLE / "config.toml")
    return read_mission([SAMPLE / "mission"], config).data, config


def _verdict(data: SensorData, config: Config, estimator: str):
    options = EstimatorOptions()
    return judge(run_estimator(data, config, estimator, options), data, config, options)


@pytest.mark.parametrize("estimator", ["isam2", "ekf-hydro"])
def test_clean_mission_is_ok(sample, estimator: str) -> None:
    data, config = sample
    verdict = _verdict(data, config, estimator)
    assert verdict.status is Status.OK, [r.line() for r in verdict.reasons]
    assert 0.95 < verdict.checks.get("speed_ratio", 1.0) < 1.05


def test_paper_mode_filter_is_suspect_with_its_cause(sample) -> None:
    """The paper's kinematic EKF has no bias states: its DVL residuals are ~30x their NIS."""
    data, config = sample
    verdict = _verdict(data, config, "ekf-kinematic")
    assert verdict.status is Status.SUSPECT
    assert any("--extended" in r.cause for r in verdict.reasons)


def test_gyro_in_degrees_fails_naming_the_unit(sample) -> None:
    data, config = sample
    in_degrees = dataclasses.replace(data.imu, omega_imu=np.degrees(data.imu.omega_imu))
    verdict = _verdict(dataclasses.replace(data, imu=in_degrees), config, "ekf-kinematic")
    assert verdict.status is Status.FAILED
    gyro = [r for r in verdict.reasons if r.check == "gyro_field_scale"]
    assert gyro and 'gyro_unit = "deg/s"' in gyro[0].cause
    assert verdict.checks["gyro_field_scale"] == pytest.approx(1 / 57.3, rel=0.1)
    assert verdict.checks["depth_scale"] is None  # attitude not trusted: no depth unit guess


@pytest.mark.parametrize(
    ("rpy_deg", "proposed"),
    [((0.0, 90.0, 0.0), "rpy_deg = [0.0, 90.0, 45.0]"), ((0.0, 0.0, 180.0), "[0.0, 0.0, -135.0]")],
)
def test_dvl_mounted_otherwise_fails_naming_the_mounting(sample, rpy_deg, proposed: str) -> None:
    """The DVL really sits rotated by ``rpy_deg`` from its configured mounting (rpy 0, 0, 45)."""
    data, config = sample
    R_extra = rpy_to_R(*np.radians(rpy_deg))
    assert data.dvl is not None
    rotated = dataclasses.replace(data.dvl, v_dvl=data.dvl.v_dvl @ R_extra)
    verdict = _verdict(dataclasses.replace(data, dvl=rotated), config, "isam2")
    assert verdict.status is Status.FAILED
    mounting = [r for r in verdict.reasons if r.check == "dvl_mounting"]
    assert mounting and proposed in mounting[0].cause, [r.line() for r in verdict.reasons]
    # fitted from the IMU and the DVL alone: within 3 sigma of roll about the direction of a
    # 220 s transect (about 2 deg; the quick fit gives 85.7 deg for the pitched and 178.0 deg
    # for the yawed mounting)
    assert verdict.checks["dvl_mounting_deg"] == pytest.approx(max(map(abs, rpy_deg)), abs=6.0)


def test_kpa_read_as_pa_is_suspect(sample) -> None:
    data, config = sample
    assert data.depth is not None
    shallow = dataclasses.replace(data.depth, depth=data.depth.depth / 1000.0)
    verdict = _verdict(dataclasses.replace(data, depth=shallow), config, "ekf-hydro")
    assert verdict.status is Status.SUSPECT
    assert any(r.check == "depth_shallow" and "unit" in r.cause for r in verdict.reasons)


def test_reconstruct_prints_the_reasons_and_strict_fails(tmp_path: Path) -> None:
    raw = tomllib.loads((SAMPLE / "config.toml").read_text())
    raw["sensors"]["dvl"]["mounting"]["rpy_deg"] = [0.0, 90.0, 45.0]  # configured wrongly
    config = tmp_path / "wrong-mounting.toml"
    config.write_text(tomli_w.dumps(raw))
    args = ["reconstruct", str(SAMPLE / "mission"), "--config", str(config), "--no-report"]
    loose = CliRunner().invoke(main, [*args, "-q", "-o", str(tmp_path / "a")])
    assert loose.exit_code == 0, loose.output
    assert "hydronav: failed:" in loose.stderr and "mounting" in loose.stderr
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert summary["verdict"]["status"] == "failed"
    strict = CliRunner().invoke(main, [*args, "-q", "--strict", "-o", str(tmp_path / "b")])
    assert strict.exit_code == 1
    assert (tmp_path / "b" / "summary.json").is_file()  # the outputs are kept
