"""``hydronav reconstruct`` on recordings with another team's conventions, left unfixed:
never exit 0 with a silently wrong result. A unit error stops at ingestion with the key to
set; a repaired time base is reported and the result is ``ok``; a DVL mounted otherwise
gives exit 0 with the verdict ``failed`` and the mounting to set on stderr (``--strict``:
exit 1)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from smoother.cli import main
from smoother.simulate.options import Quirks
from smoother.simulate.recording import write_mission

SEED, DURATION_S = 4, 60.0


def _reconstruct(quirks: Quirks, tmp_path: Path, *extra: str):
    folder = tmp_path / "sim"
    write_mission(folder, "lake-transect", seed=SEED, duration_s=DURATION_S, quirks=quirks)
    out = tmp_path / "out"
    args = ["reconstruct", str(folder / "mission"), "--config", str(folder / "config.toml")]
    result = CliRunner().invoke(main, [*args, "--no-report", "-q", *extra, "-o", str(out)])
    summary = json.loads((out / "summary.json").read_text()) if out.is_dir() else None
    return result, summary


@pytest.mark.parametrize(
    ("quirks", "key"),
    [
        (Quirks(gyro_unit="deg/s"), 'gyro_unit = "deg/s"'),
        (Quirks(accel_unit="g"), 'accel_unit = "g"'),
        (Quirks(pressure_unit="kPa"), 'unit = "kPa"'),
    ],
    ids=["gyro deg/s", "accelerometer g", "pressure kPa"],
)
def test_a_unit_error_stops_with_the_key_to_set(quirks: Quirks, key: str, tmp_path) -> None:
    result, summary = _reconstruct(quirks, tmp_path)
    assert result.exit_code == 1 and summary is None
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and "Traceback" not in result.output


@pytest.mark.parametrize(
    "quirks",
    [Quirks(zero_imu_stamps=True), Quirks(clock_offsets_s=(("dvl", 1000.0),))],
    ids=["zero IMU stamps", "DVL on another clock"],
)
def test_a_repaired_time_base_is_reported_and_ok(quirks: Quirks, tmp_path) -> None:
    result, summary = _reconstruct(quirks, tmp_path)
    assert result.exit_code == 0, result.output
    assert summary is not None and summary["verdict"]["status"] == "ok"
    assert summary["repairs"] and "data repairs" in result.stderr


@pytest.mark.parametrize(
    ("rpy_deg", "proposed"),
    [
        ((0.0, 90.0, 0.0), "rpy_deg = [0.0, 90.0, 45.0]"),
        ((0.0, 0.0, 180.0), "rpy_deg = [0.0, 0.0, -135.0]"),
        ((0.0, 0.0, 45.0), "rpy_deg = [0.0, 0.0, 90.0]"),
    ],
    ids=["pitched 90", "yawed 180", "yawed 45"],
)
def test_a_dvl_mounted_otherwise_fails_with_the_mounting(rpy_deg, proposed, tmp_path) -> None:
    result, summary = _reconstruct(Quirks(dvl_rotation_rpy_deg=rpy_deg), tmp_path)
    assert result.exit_code == 0, result.output
    assert summary is not None and summary["verdict"]["status"] == "failed"
    assert proposed in result.stderr and "hydronav: verdict failed" in result.stderr


def test_strict_turns_a_failed_verdict_into_exit_1(tmp_path) -> None:
    quirks = Quirks(dvl_rotation_rpy_deg=(0.0, 0.0, 180.0))
    result, summary = _reconstruct(quirks, tmp_path, "--estimator", "ekf-kinematic", "--strict")
    assert result.exit_code == 1
    assert summary is not None and summary["verdict"]["status"] == "failed"
