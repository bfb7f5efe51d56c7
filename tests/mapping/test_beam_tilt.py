"""The DVL's tilt from its beams where passes cross: the sensitivities against central
differences, the tilt against the simulated head's, the map placed with it, the boresight
updated with it, and ``reconstruct --map`` and ``hydronav map`` on a recording whose DVL
head is mounted rotated."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from smoother.calibration import BoresightPrior
from smoother.cli import main
from smoother.mapping.beam_tilt import NO_CROSSING, beam_tilt, tilt_points
from smoother.mapping.points import (
    BeamMounting,
    SeabedPoints,
    beam_geometry,
    beam_mounting,
    seabed_points,
)
from smoother.mapping.seabed_map import MapOptions, build_map, crossover_summary
from smoother.rotations import rpy_to_R, so3_exp, so3_log
from smoother.simulate import DvlMessage, run_scenario
from smoother.simulate.mission import Simulation
from smoother.simulate.options import Quirks
from smoother.simulate.recording import write_mission
from tests.mapping.conftest import DURATION_S, drifting_estimate, metre_drift, read_recording

#: The head's rotation in the DVL's own axes (the Falcon's DVL is yawed 45 deg in the body).
HEAD_RPY_DEG = (1.0, -0.5, 2.0)


def _quirks() -> Quirks:
    return Quirks(dvl_rotation_rpy_deg=HEAD_RPY_DEG, dvl_head_rotated=True)


@pytest.fixture(scope="module")
def rotated() -> Simulation:
    return run_scenario(
        "seabed-survey",
        seed=1,
        duration_s=DURATION_S,
        dvl_message=DvlMessage.A50,
        quirks=_quirks(),
    )


def _true_tilt_deg(sim: Simulation, R_b_dvl: np.ndarray) -> np.ndarray:
    """``e_b`` (deg) with ``R_b_dvl,true = Exp(e_b) R_b_dvl``."""
    R_true = rpy_to_R(*np.radians(sim.info["dvl"]["true_mounting_rpy_deg"]))
    return np.degrees(so3_log(R_true @ R_b_dvl.T))


def test_depth_sensitivities_are_the_central_differences(survey) -> None:
    """The sensitivity of each map point's depth to a turn of the DVL about body x and y,
    against the points placed (:func:`seabed_points`) with the mounting turned by +-h."""
    estimate = drifting_estimate(survey, metre_drift)
    dvl, spec = survey.sensor_data.dvl, survey.config.sensors.dvl
    geometry = beam_geometry(dvl, spec)
    configured = beam_mounting(estimate, spec)
    base = so3_exp(np.radians([0.3, -0.2, 0.0])) @ configured.R_b_dvl
    mounting = BeamMounting(base, configured.t_b_dvl, "turned")

    def placed(R_b_dvl: np.ndarray) -> SeabedPoints:
        turned = BeamMounting(R_b_dvl, configured.t_b_dvl, "turned")
        return seabed_points(estimate, dvl, spec, geometry, turned)

    points = placed(base)
    sensitivity = tilt_points(estimate, dvl, geometry, mounting, points).sensitivity
    step = 1e-6
    for axis in range(2):
        delta = np.zeros(3)
        delta[axis] = step
        plus, minus = placed(so3_exp(delta) @ base), placed(so3_exp(-delta) @ base)
        numeric = (plus.p_n[:, 2] - minus.p_n[:, 2]) / (2.0 * step)
        np.testing.assert_allclose(sensitivity[:, axis], numeric, atol=1e-5)


def test_the_tilt_of_a_rotated_head_from_a_drifting_trajectory(rotated) -> None:
    estimate = drifting_estimate(rotated, metre_drift)
    spec = rotated.config.sensors.dvl
    truth = _true_tilt_deg(rotated, spec.mounting.R_b_s)
    seabed = build_map(estimate, rotated.sensor_data, rotated.config)
    tilt = seabed.tilt
    assert tilt is not None and tilt.residual.status == "determined"
    error = np.degrees(tilt.theta_b) - truth[:2]
    sigma = np.degrees(tilt.residual.sigma_b)
    assert np.all(np.abs(error) < 0.15), (error, sigma)
    assert np.all(np.abs(error) < 3.0 * sigma + 0.02), (error, sigma)
    assert np.all(sigma < 0.1)
    assert tilt.rounds >= 2 and "turned by the beams' tilt" in seabed.mounting
    entry = tilt.to_json()
    assert entry["applied"] and entry["crossings"] >= 2
    # placed with it, the passes agree in depth (on the true trajectory: the drift's
    # horizontal offsets would dominate the check)
    exact = drifting_estimate(rotated, lambda t: np.zeros((t.size, 3)))
    plain = build_map(exact, rotated.sensor_data, rotated.config, MapOptions(tilt=False))
    seabed = build_map(exact, rotated.sensor_data, rotated.config)
    before, after = crossover_summary(plain.crossings), crossover_summary(seabed.crossings)
    assert after["height_rms_m"] < 0.7 * before["height_rms_m"], (before, after)


def test_a_flat_seabed_shows_the_tilt_too(flat_survey) -> None:
    """On a flat seabed the registration has no offset to give, and none is needed: the
    passes' points on the same spot still differ by the tilt."""
    estimate = drifting_estimate(flat_survey, metre_drift)
    spec = flat_survey.config.sensors.dvl
    truth = _true_tilt_deg(flat_survey, spec.mounting.R_b_s)
    seabed = build_map(estimate, flat_survey.sensor_data, flat_survey.config)
    assert seabed.tilt is not None and seabed.tilt.residual.status == "determined"
    error = np.degrees(seabed.tilt.theta_b) - truth[:2]
    assert np.all(np.abs(error) < 0.1), error


def test_without_a_crossing_there_is_no_tilt(survey) -> None:
    estimate = drifting_estimate(survey, metre_drift)
    dvl, spec = survey.sensor_data.dvl, survey.config.sensors.dvl
    geometry, mounting = beam_geometry(dvl, spec), beam_mounting(estimate, spec)
    points = seabed_points(estimate, dvl, spec, geometry, mounting)
    tilt = beam_tilt(estimate, dvl, geometry, mounting, points, crossings=())
    assert tilt.status == NO_CROSSING
    assert tilt.to_json()["about_body_xy_deg"] is None


def test_the_boresight_updated_with_the_tilt_is_the_kalman_update_about_the_body_axes() -> None:
    """A DVL yawed 45 deg: the velocities' boresight has its roll about body x loose; the
    beams measure body x and y; the update equals the Kalman update of ``e_b = R d``."""
    R_configured = rpy_to_R(0.0, 0.0, np.radians(45.0))
    B = rpy_to_R(*np.radians([0.3, -0.2, 1.5]))
    R = R_configured @ B
    cov_b = np.diag(np.radians([0.4, 0.02, 0.1]) ** 2)
    cov_d = R.T @ cov_b @ R  # body-axis covariance in the DVL frame's tangent
    prior = BoresightPrior((0.3, -0.2, 1.5), tuple(tuple(r) for r in cov_d))
    theta_b = np.radians([0.35, -0.01])
    cov_theta = np.diag(np.radians([0.03, 0.01]) ** 2)
    updated = prior.with_beam_tilt(R_configured, theta_b, cov_theta)
    H = np.eye(3)[:2]
    K = cov_b @ H.T @ np.linalg.inv(H @ cov_b @ H.T + cov_theta)
    e_b = K @ theta_b
    expected = so3_exp(e_b) @ R
    np.testing.assert_allclose(R_configured @ updated.rotation(), expected, atol=1e-7)
    P_b = (np.eye(3) - K @ H) @ cov_b
    # the covariance stays on the tangent at the prior's rotation (the reset Jacobian
    # I - S(d)/2 differs from the identity by the update's angle, here 0.006 rad)
    got_b = R @ np.asarray(updated.cov_rad2) @ R.T
    np.testing.assert_allclose(got_b, P_b, atol=1e-12)
    assert np.sqrt(got_b[0, 0]) < np.radians(0.031)


@pytest.fixture(scope="module")
def rotated_on_disk(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("rotated-head") / "sim"
    write_mission(
        folder,
        "seabed-survey",
        seed=1,
        duration_s=DURATION_S,
        dvl_message=DvlMessage.A50,
        quirks=_quirks(),
    )
    return folder


def test_reconstruct_and_map_find_the_tilt_once(rotated_on_disk: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = [
        "reconstruct",
        str(rotated_on_disk / "mission"),
        "--config",
        str(rotated_on_disk / "config.toml"),
        "--map",
        "-o",
        str(out),
        "-q",
    ]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    tilt = summary["seabed"]["dvl_tilt"]
    assert tilt["status"] == "determined" and tilt["applied"], tilt
    _, config = read_recording(rotated_on_disk)
    info = json.loads((rotated_on_disk / "scenario.json").read_text())["dvl"]
    R_true = rpy_to_R(*np.radians(info["true_mounting_rpy_deg"]))
    # the smoother's boresight is off: the configured mounting, and the beams' tilt on it
    truth = np.degrees(so3_log(R_true @ config.sensors.dvl.mounting.R_b_s.T))
    assert np.all(np.abs(np.asarray(tilt["about_body_xy_deg"]) - truth[:2]) < 0.15), tilt
    calibration = json.loads((out / "calibration.json").read_text())
    boresight = calibration["dvl_boresight"]
    assert boresight["from_velocities"] is None and boresight["beam_tilt"]["applied"]
    assert summary["calibration"]["dvl_boresight"] == boresight
    assert "DVL tilt about body x, y" in (out / "report.html").read_text()
    sigma_x, sigma_y, sigma_z = boresight["sigma_body_deg"]
    assert sigma_x < 0.1 and sigma_y < 0.1 and sigma_z == pytest.approx(2.0, rel=0.05)
    # mapping the folder again places the beams with that boresight and does not count the
    # same beams twice
    again = CliRunner().invoke(main, ["map", str(out), "--json"])
    assert again.exit_code == 0, again.output
    assert json.loads((out / "calibration.json").read_text()) == calibration
    remapped = json.loads((out / "summary.json").read_text())["seabed"]
    assert "estimated boresight" in remapped["mounting"]
    residual = np.asarray(remapped["dvl_tilt"]["about_body_xy_deg"])
    assert np.all(np.abs(residual) < 0.1), residual
    plain = CliRunner().invoke(main, ["map", str(out), "--no-tilt", "--no-mesh", "--json"])
    assert plain.exit_code == 0, plain.output
    unturned = json.loads((out / "summary.json").read_text())["seabed"]
    assert unturned["dvl_tilt"] is None and "turned" not in unturned["mounting"]


def test_the_simulator_turns_the_head_on_request(tmp_path: Path) -> None:
    """``simulate --dvl-head-rotated``: scenario.json says so, and the beams' ranges change
    with the head's roll, where a frame convention's rotation leaves them as the configured
    mounting points them."""
    ranges = {}
    for flag in ((), ("--dvl-head-rotated",)):
        out = tmp_path / ("head" if flag else "frame")
        args = [
            "simulate",
            *("--scenario", "seabed-survey", "--seed", "1", "--duration", "30"),
            *("--dvl-message", "a50", "--perfect-sensors", "--dvl-rotation", "3,0,0"),
            *flag,
            *("-o", str(out)),
        ]
        result = CliRunner().invoke(main, args)
        assert result.exit_code == 0, result.output
        info = json.loads((out / "scenario.json").read_text())
        assert info["quirks"]["dvl_head_rotated"] is bool(flag)
        data, _ = read_recording(out)
        ranges[bool(flag)] = np.nanmedian(data.data.dvl.beam_ranges, axis=0)
    assert not np.allclose(ranges[True], ranges[False], rtol=1e-3)
