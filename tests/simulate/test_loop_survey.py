"""The loop-survey scenario: a long lawnmower block with cross lines over terrain, and the
magnetometer's slowly varying heading error."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from smoother.rotations import R_to_rpy
from smoother.simulate import DvlMessage, run_scenario
from smoother.simulate.scenarios import Goto, get_scenario
from smoother.simulate.sensor_errors import HeadingDrift


def test_the_plan_covers_two_hours_of_lines_and_cross_lines() -> None:
    scenario = get_scenario("loop-survey")
    assert scenario.base_duration_s == 7200.0
    legs = scenario.plan(scenario.base_duration_s)
    targets = np.array([(leg.north, leg.east) for leg in legs if isinstance(leg, Goto)])
    length = float(np.sum(np.linalg.norm(np.diff(targets, axis=0), axis=1)))
    assert length / 0.6 > 7200.0  # the legs outlast the mission at 0.6 m/s
    assert np.ptp(targets[:, 0]) == 150.0 and np.ptp(targets[:, 1]) == 150.0
    assert scenario.mag_heading_drift == HeadingDrift(amplitude_deg=0.5, period_s=14400.0)


def test_heading_drift_turns_the_measured_field() -> None:
    drift = HeadingDrift(amplitude_deg=2.0, period_s=400.0)
    R = drift.apply(np.array([0.0, 100.0, 200.0]), np.tile(np.eye(3), (3, 1, 1)))
    yaw = [math.degrees(R_to_rpy(r)[2]) for r in R]
    np.testing.assert_allclose(yaw, [0.0, 2.0, 0.0], atol=1e-9)


def test_a_short_loop_survey_simulates_with_beam_ranges() -> None:
    sim = run_scenario("loop-survey", seed=1, duration_s=60.0, dvl_message=DvlMessage.A50)
    dvl = sim.sensor_data.dvl
    assert dvl is not None and dvl.beam_ranges.shape[1] == 4
    assert np.mean(np.isfinite(dvl.beam_ranges)) > 0.8
    assert sim.info["magnetometer"]["heading_drift"] == {"amplitude_deg": 0.5, "period_s": 14400.0}


def test_the_drift_turns_the_field_the_magnetometer_measures() -> None:
    """The same seed with and without a 5 deg drift peaking at 60 s: the horizontal field
    in the (level) body turns by 5 deg the other way."""
    scenario = get_scenario("loop-survey")
    drifting = dataclasses.replace(
        scenario, mag_heading_drift=HeadingDrift(amplitude_deg=5.0, period_s=240.0)
    )
    runs = [
        run_scenario(s, seed=3, duration_s=61.0, perfect_sensors=False)
        for s in (dataclasses.replace(scenario, mag_heading_drift=None), drifting)
    ]
    angles = []
    for sim in runs:
        mag = sim.sensor_data.mag
        assert mag is not None
        k = int(np.searchsorted(mag.t_ns, sim.sensor_data.t_start_ns + 60_000_000_000))
        m = np.mean(mag.m_mag[k - 50 : k + 50], axis=0)
        angles.append(math.degrees(math.atan2(m[1], m[0])))
    assert angles[0] - angles[1] == pytest.approx(5.0, abs=0.3)
