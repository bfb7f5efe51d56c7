"""IMU unit keys, the gyro unit check, plausibility-ranked detection and readable findings."""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from smoother.bag import inspect_bags
from smoother.bag.adapters.base import Conversion
from smoother.bag.adapters.imu import ImuAdapter
from smoother.bag.dvl_mounting import nearest_right_angles, rotation_error_deg, rpy_deg_of
from smoother.bag.findings import Check, Findings
from smoother.bag.gyro_unit import fit_against_field, fit_against_orientation
from smoother.bag.probe import pressure_plausibility
from smoother.cli import main
from smoother.config.model import TopicSpec
from smoother.config.topics import parse_topics, topics_to_toml
from smoother.errors import ConfigError
from smoother.rotations import R_to_quat_wxyz, rpy_to_R, so3_exp
from smoother.simulate.options import Quirks
from smoother.simulate.recording import write_mission
from tests.bag.bagkit import Message, MessageMaker, bag_path, nav_mission, write_bag


def test_imu_unit_keys_parse_and_write_back() -> None:
    table = {"imu": {"topic": "/imu", "gyro_unit": "deg/s", "accel_unit": "g"}}
    topics = parse_topics(table, "test.toml")
    assert topics["imu"].options == {"gyro_unit": "deg/s", "accel_unit": "g"}
    assert parse_topics(topics_to_toml(topics), "again") == topics


@pytest.mark.parametrize(
    ("key", "value", "hint"),
    [("gyro_unit", "deg/h", '"rad/s", "deg/s"'), ("accel_unit", "mg", '"m/s^2", "g"')],
)
def test_an_imu_unit_a_driver_does_not_use_is_refused(key: str, value: str, hint: str) -> None:
    with pytest.raises(ConfigError, match=rf"topics\.imu\.{key}.*{re.escape(hint)}"):
        parse_topics({"imu": {"topic": "/imu", key: value}}, "test.toml")


def test_the_adapter_converts_deg_s_and_g_once() -> None:
    spec = TopicSpec("imu", "/imu", options={"gyro_unit": "deg/s", "accel_unit": "g"})
    adapter = ImuAdapter(spec, Conversion(), Findings())
    row = [10.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, -1.0]
    samples = adapter.convert(np.array([1, 2], dtype=np.int64), np.array([row, row]))
    assert samples.omega_imu[0] == pytest.approx([np.deg2rad(10.0), 0.0, 0.0])
    assert samples.f_imu[0] == pytest.approx([0.0, 0.0, -9.80665])  # FLU up -> FRD


def _turning(rate_rad_s: float, seconds: float = 20.0) -> tuple[np.ndarray, np.ndarray]:
    t_ns = np.arange(0, round(seconds * 100)) * 10_000_000
    angle = rate_rad_s * np.sin(0.3 * t_ns * 1e-9) / 0.3  # yaw swinging back and forth
    omega = np.zeros((t_ns.shape[0], 3))
    omega[:, 2] = rate_rad_s * np.cos(0.3 * t_ns * 1e-9)
    return t_ns, np.column_stack([angle, omega])


def test_the_gyro_unit_follows_from_the_orientation_and_from_the_field() -> None:
    t_ns, columns = _turning(0.2)
    angle, omega = columns[:, 0], columns[:, 1:]
    q_xyzw = np.array([R_to_quat_wxyz(rpy_to_R(0.0, 0.0, a))[[1, 2, 3, 0]] for a in angle])
    published_deg = np.rad2deg(omega)  # a driver in deg/s, read as rad/s
    fit = fit_against_orientation(t_ns, published_deg, q_xyzw, "rad/s")
    assert fit is not None and fit.best() == "deg/s"
    assert fit_against_orientation(t_ns, omega, q_xyzw, "rad/s").best() == "rad/s"  # type: ignore[union-attr]
    field_n = np.array([15.7e-6, 1.1e-6, 48.0e-6])
    m_b = np.array([rpy_to_R(0.0, 0.0, a).T @ field_n for a in angle])
    fit = fit_against_field(t_ns, published_deg, t_ns, m_b, "rad/s")
    assert fit is not None and fit.best() == "deg/s"


def test_a_pressure_in_kpa_is_proposed_as_kpa_and_a_housing_sensor_ranks_low() -> None:
    conversion = Conversion()
    depth_m = np.linspace(0.5, 12.0, 200)
    kpa = (101325.0 + 1000.0 * 9.81 * depth_m) / 1e3
    plausible = pressure_plausibility(kpa, conversion)
    assert plausible.unit == "kPa" and plausible.score > 0
    housing = pressure_plausibility(np.full(200, 101.3), conversion)
    assert housing.score < 0 and "leak" in housing.reason


def test_detection_passes_over_a_leak_sensor_and_says_why(tmp_path: Path) -> None:
    maker = MessageMaker("mcap")
    messages, _ = nav_mission(maker)
    pressures = [m for m in messages if m.topic == "/pressure"]
    messages = [m for m in messages if m.topic != "/pressure"]
    messages += [Message("/coug2/pressure/data", m.msgtype, m.log_ns, m.msg) for m in pressures]
    # a leak sensor reporting its housing pressure, more often than the depth sensor
    for i, m in enumerate(pressures * 2):
        messages.append(
            Message("/coug2/leak/data", m.msgtype, m.log_ns + i + 1, maker.pressure(m.log_ns, 1.0))
        )
    path = write_bag(bag_path(tmp_path, "mcap"), "mcap", sorted(messages, key=lambda m: m.log_ns))
    result = inspect_bags([path])
    section = tomllib.loads(result.suggested_toml)["topics"]
    assert section["depth"]["topic"] == "/coug2/pressure/data"
    (passed,) = result.passed_over["depth"]
    assert passed.startswith("/coug2/leak/data") and "name says leak" in passed


def test_printed_findings_keep_the_bracketed_names(tmp_path: Path) -> None:
    folder = tmp_path / "sim"
    write_mission(
        folder, "lake-transect", seed=2, duration_s=20.0, quirks=Quirks(pressure_unit="kPa")
    )
    args = ["inspect", str(folder / "mission"), "--config", str(folder / "config.toml")]
    output = CliRunner().invoke(main, args, env={"COLUMNS": "400"}).output
    assert 'set unit = "kPa" in [topics.depth]' in output
    assert "[sensors.depth] atmospheric_pressure" in output
    suggested = CliRunner().invoke(main, [*args[:2], "--suggest-config"]).output
    assert tomllib.loads(suggested)["topics"]["depth"]["unit"] == "kPa"


def test_inspect_json_carries_the_mounting_fit(tmp_path: Path) -> None:
    folder = tmp_path / "sim"
    write_mission(folder, "lake-transect", seed=2, duration_s=60.0)
    args = ["inspect", str(folder / "mission"), "--config", str(folder / "config.toml"), "--json"]
    document = json.loads(CliRunner().invoke(main, args).output)
    fit = document["dvl_mounting"]
    assert len(fit["rpy_deg"]) == 3 and len(fit["sigma_deg"]) == 3
    checks = [f["check"] for f in document["validation"]["findings"]]
    assert Check.DVL_MOUNTING.value in checks


def test_right_angle_snapping_and_angles_at_the_gimbal_lock() -> None:
    R = rpy_to_R(*np.deg2rad([0.0, 90.0, 45.0]))
    assert rotation_error_deg(rpy_to_R(*np.deg2rad(rpy_deg_of(R))), R) < 1e-9
    off = rpy_to_R(*np.deg2rad([0.0, 0.0, 180.0])) @ so3_exp(np.deg2rad([1.0, -1.0, 0.5]))
    snapped = nearest_right_angles(off)
    assert rotation_error_deg(snapped, rpy_to_R(0.0, 0.0, np.pi)) < 1e-9


def test_simulator_quirks_reach_the_bag(tmp_path: Path) -> None:
    folder = tmp_path / "sim"
    quirks = Quirks(gyro_unit="deg/s", accel_unit="g", dvl_rotation_rpy_deg=(0.0, 90.0, 0.0))
    write_mission(folder, "lake-transect", seed=2, duration_s=10.0, quirks=quirks)
    info = json.loads((folder / "scenario.json").read_text())
    assert info["quirks"]["gyro_unit"] == "deg/s"
    assert info["dvl"]["true_mounting_rpy_deg"][1] == pytest.approx(90.0, abs=1.0)
    failures = [f.check for f in inspect_bags([folder / "mission"]).report.failures]
    assert Check.IMPLAUSIBLE in failures  # |f| of 1 m/s^2


def test_bad_quirk_values_give_one_line(tmp_path: Path) -> None:
    base = ["simulate", "--scenario", "lake-transect", "--seed", "1", "-o", str(tmp_path / "o")]
    for extra, text in (
        (["--gyro-unit", "rpm"], "gyro_unit 'rpm'"),
        (["--clock-offset", "sonar=3"], "clock offset sonar=3"),
        (["--dvl-rotation", "1,2"], "--dvl-rotation '1,2'"),
    ):
        result = CliRunner().invoke(main, [*base, *extra])
        assert result.exit_code == 1 and text in result.output, result.output


def test_the_suggestion_for_a_clean_bag_is_unchanged(tmp_path: Path) -> None:
    maker = MessageMaker("mcap")
    messages, _ = nav_mission(maker)
    path = write_bag(bag_path(tmp_path, "mcap"), "mcap", messages)
    section = tomllib.loads(inspect_bags([path]).suggested_toml)["topics"]
    assert section["depth"]["unit"] == "Pa"


def test_a_mounting_fit_that_does_not_explain_the_data_proposes_nothing() -> None:
    """A fit 86 deg from the configuration but with 24 mm/s of residual where the noise
    modelled explains 10 mm/s: no fix and no failure (its angles check nothing); the same fit
    with 8 mm/s of residual fails with the mounting to set, unless the configured rotation
    explains the data as well (the likelihood-ratio test): then it agrees."""
    from smoother.bag.dvl_mounting import MountingFit, report_mounting
    from smoother.bag.findings import Decision, Finding
    from smoother.config.model import Mounting

    def finding(residual_m_s: float, excess: float | None = None) -> Finding:
        fit = MountingFit(
            R_b_dvl=rpy_to_R(*np.radians([85.1, 39.7, 174.2])),
            sigma_deg=np.array([6.6, 2.8, 3.9]),
            residual_m_s=residual_m_s,
            expected_m_s=0.01,
            windows=58,
            samples=5312,
            gyro_bias=np.zeros(3),
            accel_bias=np.zeros(3),
            configured_excess=excess,
        )
        findings = Findings()
        configured = Mounting(rpy_to_R(0.0, 0.0, np.radians(135.0)), np.array([-0.1, 0.0, 0.12]))
        report_mounting(fit, configured, findings, topic="/dvl/twist")
        return findings.items[0]

    unexplained = finding(0.024)
    assert unexplained.decision is Decision.KEEP and unexplained.fix is None
    assert "does not explain the data" in unexplained.message
    explained = finding(0.008, excess=5000.0)
    assert explained.decision is Decision.FAIL and explained.fix is not None
    as_well = finding(0.008, excess=6.0)
    assert as_well.decision is Decision.KEEP and as_well.fix is None
    assert "explains the data as well" in as_well.message


def test_the_mounting_finding_names_its_least_determined_axis() -> None:
    """A fit from a survey flown along its lines: the roll about the direction of travel
    is the axis with the largest sigma, and the finding says what manoeuvres determine it;
    a fit determined to a tenth of a degree on every axis says nothing of the kind."""
    from smoother.bag.dvl_mounting import MountingFit, report_mounting
    from smoother.bag.findings import Findings
    from smoother.config.model import Mounting

    def message(sigma_deg: list[float]) -> str:
        fit = MountingFit(
            R_b_dvl=rpy_to_R(*np.radians([0.3, 0.1, 45.2])),
            sigma_deg=np.array(sigma_deg),
            residual_m_s=0.006,
            expected_m_s=0.007,
            windows=300,
            samples=14000,
            gyro_bias=np.zeros(3),
            accel_bias=np.zeros(3),
        )
        findings = Findings()
        configured = Mounting(rpy_to_R(0.0, 0.0, np.radians(45.0)), np.zeros(3))
        report_mounting(fit, configured, findings, topic="/dvl/data")
        return findings.items[0].message

    survey = message([0.36, 0.02, 0.25])
    assert "least determined: the roll about body x (the direction of travel)" in survey
    assert "sway steps and depth changes" in survey and survey.endswith("agrees")
    assert "passes that cross (reconstruct --map finds the DVL's tilt" in survey
    assert "least determined" not in message([0.07, 0.04, 0.12])
    yaw = message([0.1, 0.02, float("inf")])
    assert "the yaw about body z" in yaw and "passes that cross" not in yaw
