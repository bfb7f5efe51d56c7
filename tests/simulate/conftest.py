"""Simulations shared by the simulator tests (session-scoped: each runs once)."""

from __future__ import annotations

import pytest

from smoother.simulate import Simulation, run_scenario

SEED = 7


@pytest.fixture(scope="session")
def perfect_transect() -> Simulation:
    """The first 60 s of the lake transect with perfect sensors."""
    return run_scenario("lake-transect", seed=SEED, duration_s=60.0, perfect_sensors=True)


@pytest.fixture(scope="session")
def realistic_transect() -> Simulation:
    """The same 60 s with realistic sensor errors (same seed: same DVL instants)."""
    return run_scenario("lake-transect", seed=SEED, duration_s=60.0)


@pytest.fixture(scope="session")
def full_transect() -> Simulation:
    """The whole lake transect (about 220 s)."""
    return run_scenario("lake-transect", seed=SEED)


@pytest.fixture(scope="session")
def survey_start() -> Simulation:
    """The first 500 s of the survey: current, lines, the first DVL outage (420-480 s)."""
    return run_scenario("survey", seed=SEED, duration_s=500.0)
