"""The smoother's online DVL boresight on ten minutes of the survey (seed 2), the DVL
mounted 1 deg rolled, -1 deg pitched and 2 deg yawed from its configured mounting (on top
of the simulator's 0.1 deg misalignment).

The rotation the motion determines is recovered within three of its sigmas about each
body axis: the yaw (sigma about 0.2 deg: it turns the DVL's velocity off the direction of
travel) and the pitch (hundredths of a degree: the depth sensor sees the heave a pitched
DVL reads), while the roll about the direction of travel stays near its prior on survey
lines without sway or heave (``sigma_body_deg``, calibration.json). A 240 s calibration
pattern (the ``identification`` run: sway steps, depth steps, turns) determines that roll
too, and the survey's smoother started from its boresight (``--calibration``) has the
whole rotation within 0.1 deg.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from smoother.calibration import ModelCalibration
from smoother.graph.options import SmootherOptions, with_model_calibration
from smoother.graph.run import run_isam2
from smoother.rotations import rpy_to_R, so3_log
from smoother.simulate import Simulation, run_scenario
from smoother.simulate.options import Quirks

pytestmark = pytest.mark.slow

APPLIED_RPY_DEG = (1.0, -1.0, 2.0)


@pytest.fixture(scope="module")
def survey_rotated_dvl() -> Simulation:
    quirks = Quirks(dvl_rotation_rpy_deg=APPLIED_RPY_DEG)
    return run_scenario("survey", seed=2, duration_s=600.0, quirks=quirks)


@pytest.fixture(scope="module")
def boresight(survey_rotated_dvl: Simulation) -> dict[str, Any]:
    sim = survey_rotated_dvl
    result = run_isam2(sim.sensor_data, sim.config, SmootherOptions(calibrate_dvl_boresight=True))
    calibration: dict[str, Any] = result.summary["calibration"]["dvl_boresight"]
    return calibration


def _body_error_deg(sim: Simulation, boresight: dict[str, Any]) -> np.ndarray:
    """True DVL mounting against the estimated one, as a rotation vector about the body
    axes (deg): ``R_b_dvl,true = Exp(e_b) R_b_dvl,est``."""
    dvl = sim.config.sensors.dvl
    assert dvl is not None
    R_est = dvl.mounting.R_b_s @ rpy_to_R(*np.radians(boresight["rpy_deg"]))
    R_true = rpy_to_R(*np.radians(sim.info["dvl"]["true_mounting_rpy_deg"]))
    return np.degrees(so3_log(R_true @ R_est.T))


def test_yaw_and_pitch_are_recovered_within_three_sigma(survey_rotated_dvl, boresight) -> None:
    error = _body_error_deg(survey_rotated_dvl, boresight)
    sigma = np.array(boresight["sigma_body_deg"])
    assert sigma[2] < 0.3 and sigma[1] < 0.1
    assert np.all(np.abs(error[1:]) <= 3.0 * sigma[1:]), (error, sigma)
    assert abs(error[2]) < 0.5 and abs(error[1]) < 0.05  # configured: 2.1 and 0.15 deg


def test_roll_about_the_direction_of_travel_is_the_undetermined_axis(
    survey_rotated_dvl, boresight
) -> None:
    error = _body_error_deg(survey_rotated_dvl, boresight)
    sigma = np.array(boresight["sigma_body_deg"])
    assert sigma[0] > 2.0 * sigma[2] and sigma[0] > 10.0 * sigma[1]
    assert sigma[0] < boresight["prior_sigma_deg"]
    assert abs(error[0]) <= 3.0 * sigma[0], (error, sigma)


def test_a_calibration_pattern_gives_the_survey_the_roll(survey_rotated_dvl) -> None:
    quirks = Quirks(dvl_rotation_rpy_deg=APPLIED_RPY_DEG)
    pattern = run_scenario("identification", seed=2, quirks=quirks)
    options = SmootherOptions(calibrate_dvl_boresight=True)
    first = run_isam2(pattern.sensor_data, pattern.config, options).summary["calibration"]
    assert np.array(first["dvl_boresight"]["sigma_body_deg"])[0] < 0.15
    calibration = ModelCalibration.from_mapping(first, source="the calibration pattern")
    sim = survey_rotated_dvl
    survey = run_isam2(sim.sensor_data, sim.config, with_model_calibration(options, calibration))
    boresight = survey.summary["calibration"]["dvl_boresight"]
    error = _body_error_deg(sim, boresight)
    assert float(np.linalg.norm(error)) < 0.1, error  # alone: 0.32 deg, about body x
    assert np.array(boresight["sigma_body_deg"])[0] < 0.15
    assert boresight["prior"]["rpy_deg"] == first["dvl_boresight"]["rpy_deg"]
