"""Short simulated surveys for the terrain loop closures, one per session each: over the
seabed-survey's terrain with a drifting magnetometer heading (the drift the closures
remove), over a flat seabed and over sand waves along one direction only."""

from __future__ import annotations

import dataclasses

import pytest

from smoother.estimate import EstimatorOptions
from smoother.pipeline.terrain_loops import TerrainLoopRun, smooth_with_terrain_loops
from smoother.simulate import DvlMessage, run_scenario
from smoother.simulate.mission import Simulation
from smoother.simulate.scenarios import get_scenario
from smoother.simulate.seabed import SandWaves, Seabed
from smoother.simulate.sensor_errors import HeadingDrift

#: Long enough for the cross lines to cross every line of the block.
DURATION_S = 900.0
#: The direction (deg, clockwise from north) along which the one-direction sand waves vary.
SAND_WAVE_DIRECTION_DEG = 30.0


def _survey(seabed: Seabed | None = None) -> Simulation:
    scenario = dataclasses.replace(
        get_scenario("seabed-survey"),
        mag_heading_drift=HeadingDrift(amplitude_deg=3.0, period_s=3600.0),
    )
    if seabed is not None:
        scenario = dataclasses.replace(scenario, seabed=seabed)
    return run_scenario(scenario, seed=2, duration_s=DURATION_S, dvl_message=DvlMessage.A50)


@pytest.fixture(scope="session")
def drifting_survey() -> Simulation:
    return _survey()


@pytest.fixture(scope="session")
def drifting_run(drifting_survey: Simulation) -> TerrainLoopRun:
    return smooth_with_terrain_loops(
        drifting_survey.sensor_data, drifting_survey.config, EstimatorOptions()
    )


@pytest.fixture(scope="session")
def flat_survey() -> Simulation:
    return _survey(Seabed(depth=20.0))


@pytest.fixture(scope="session")
def sand_wave_survey() -> Simulation:
    waves = SandWaves(amplitude=0.3, wavelength=12.0, direction_deg=SAND_WAVE_DIRECTION_DEG)
    return _survey(Seabed(depth=20.0, sand_waves=(waves,)))
