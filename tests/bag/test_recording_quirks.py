"""Recordings with another team's conventions: inspect names the fault and the fix, and with
the fix in the configuration reconstruct navigates as well as on the clean recording.

Each quirk is a 60 s lake transect from the simulator (same seed as the clean one: same
truth); the fix is the configuration key the finding proposes, applied to the
config.toml written beside the bag; the smoother's horizontal RMS position error
against truth.tum must be within 10 % of the clean recording's.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w

from smoother.bag import inspect_bags
from smoother.bag.findings import Decision, Finding
from smoother.config.loader import load_config
from smoother.simulate.options import Quirks
from smoother.simulate.recording import write_mission
from tests.bag.accuracy import horizontal_rms_m

SEED = 4
DURATION_S = 60.0

Fix = Callable[[dict[str, Any]], None]


def _simulate(folder: Path, quirks: Quirks) -> Path:
    write_mission(folder, "lake-transect", seed=SEED, duration_s=DURATION_S, quirks=quirks)
    return folder


def _findings(folder: Path) -> list[Finding]:
    result = inspect_bags([folder / "mission"], config=load_config(folder / "config.toml"))
    return list(result.report.findings)


def _fixed(folder: Path, fix: Fix) -> Path:
    document = tomllib.loads((folder / "config.toml").read_text())
    fix(document)
    path = folder / "config-fixed.toml"
    path.write_text(tomli_w.dumps(document))
    return path


@pytest.fixture(scope="module")
def clean_error_m(tmp_path_factory: pytest.TempPathFactory) -> float:
    folder = _simulate(tmp_path_factory.mktemp("clean") / "sim", Quirks())
    assert not [f for f in _findings(folder) if f.decision is Decision.FAIL]
    return horizontal_rms_m(folder, folder / "config.toml", folder / "out")


def _stated_error_m(quirks: Quirks, tmp_path: Path) -> float:
    """The error of the same recording with its true mounting stated in config.toml.

    A DVL turned on the vehicle puts its noise on other body axes, so the clean
    reference of a mounting case is the same DVL, correctly configured.
    """
    stated = Quirks(dvl_rotation_rpy_deg=quirks.dvl_rotation_rpy_deg, state_true_mounting=True)
    folder = _simulate(tmp_path / "stated", stated)
    mounting = [f for f in _findings(folder) if f.check.value == "dvl_mounting"]
    assert [f.decision for f in mounting] == [Decision.KEEP]
    assert mounting[0].message.endswith("agrees")
    return horizontal_rms_m(folder, folder / "config.toml", tmp_path / "stated-out")


def _set_topic(role: str, key: str, value: object) -> Fix:
    def fix(document: dict[str, Any]) -> None:
        document["topics"][role][key] = value

    return fix


def _set_mounting(rpy_deg: list[float], t_b: list[float]) -> Fix:
    def fix(document: dict[str, Any]) -> None:
        document["sensors"]["dvl"]["mounting"] = {"rpy_deg": rpy_deg, "t_b": t_b}

    return fix


_MOUNTING_FIX = re.compile(r"rpy_deg = \[([^\]]*)\], t_b = \[([^\]]*)\]")


def _proposed_mounting(finding: Finding) -> Fix:
    match = _MOUNTING_FIX.search(finding.message)
    assert match is not None, finding.message
    rpy, t_b = ([float(v) for v in group.split(",")] for group in match.groups())
    return _set_mounting(rpy, t_b)


CASES = {
    "gyro in deg/s": (
        Quirks(gyro_unit="deg/s"),
        'set gyro_unit = "deg/s" in [topics.imu]',
        _set_topic("imu", "gyro_unit", "deg/s"),
    ),
    "accelerometer in g": (
        Quirks(accel_unit="g"),
        'set accel_unit = "g" in [topics.imu]',
        _set_topic("imu", "accel_unit", "g"),
    ),
    "pressure in kPa": (
        Quirks(pressure_unit="kPa"),
        'set unit = "kPa" in [topics.depth]',
        _set_topic("depth", "unit", "kPa"),
    ),
    "zero IMU stamps": (
        Quirks(zero_imu_stamps=True),
        'stamp = "log" in [topics.imu]',
        _set_topic("imu", "stamp", "log"),
    ),
    "DVL on another clock": (
        Quirks(clock_offsets_s=(("dvl", 1000.0),)),
        'stamp = "log" in [topics.dvl]',
        _set_topic("dvl", "stamp", "log"),
    ),
    "DVL pitched 90 deg": (Quirks(dvl_rotation_rpy_deg=(0.0, 90.0, 0.0)), "rpy_deg = [", None),
    "DVL yawed 180 deg": (Quirks(dvl_rotation_rpy_deg=(0.0, 0.0, 180.0)), "rpy_deg = [", None),
}


@pytest.mark.parametrize("name", list(CASES))
def test_inspect_names_the_fix_and_the_fix_navigates(
    name: str, clean_error_m: float, tmp_path: Path
) -> None:
    quirks, fix_text, fix = CASES[name]
    folder = _simulate(tmp_path / "sim", quirks)
    naming = [f for f in _findings(folder) if fix_text in f.message]
    assert naming, f"no finding proposes {fix_text!r}"
    reference = clean_error_m
    if fix is None:  # the mounting: apply the proposed angles
        assert naming[0].decision is Decision.FAIL
        fix = _proposed_mounting(naming[0])
        reference = _stated_error_m(quirks, tmp_path)
    error = horizontal_rms_m(folder, _fixed(folder, fix), tmp_path / "out")
    assert error <= 1.10 * reference, (name, error, reference)


def test_the_true_mounting_can_be_stated(tmp_path: Path) -> None:
    quirks = Quirks(dvl_rotation_rpy_deg=(0.0, 0.0, 180.0), state_true_mounting=True)
    folder = _simulate(tmp_path / "sim", quirks)
    config = load_config(folder / "config.toml")
    assert config.sensors.dvl is not None
    R = config.sensors.dvl.mounting.R_b_s
    # the Falcon's 45 deg, turned by 180 deg
    assert np.rad2deg(np.arctan2(R[1, 0], R[0, 0])) == pytest.approx(-135.0, abs=1e-6)
