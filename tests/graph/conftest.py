"""Simulated missions shared by the smoother tests (fixed seeds, built once per session)."""

from __future__ import annotations

import dataclasses

import pytest

from smoother.simulate import Simulation, run_scenario
from smoother.simulate.scenarios import SCENARIOS, Current


@pytest.fixture(scope="session")
def lake_short() -> Simulation:
    """60 s of the lake transect, realistic sensors, model mismatch."""
    return run_scenario("lake-transect", seed=11, duration_s=60.0)


@pytest.fixture(scope="session")
def lake() -> Simulation:
    """The whole lake transect (about 220 s), realistic sensors, model mismatch."""
    return run_scenario("lake-transect", seed=1)


@pytest.fixture(scope="session")
def survey_constant_current() -> Simulation:
    """Ten minutes of the survey, realistic sensors, a constant 0.2 m/s current."""
    scenario = dataclasses.replace(
        SCENARIOS["survey"],
        name="survey-constant-current",
        current=Current(speed=0.2, towards_deg=60.0),
    )
    return run_scenario(scenario, seed=5, duration_s=600.0)
