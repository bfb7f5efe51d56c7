"""Identification data shared by the tests (session-scoped: each runs once).

The truth vehicle is the packaged Falcon with every coefficient 20-40 % off
(:class:`smoother.simulate.truth_vehicle.CoefficientOffsets`, seed 1) and no further
mismatch, so that its coefficients are the truth the identification must find.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest

from smoother.estimate import Estimate, EstimatorOptions
from smoother.identify.series import MissionSeries, mission_series
from smoother.pipeline.registry import run_estimator
from smoother.simulate import Simulation, run_scenario
from smoother.simulate.scenarios import Cruise, Hold, get_scenario
from smoother.simulate.truth_vehicle import CoefficientOffsets

OFFSETS = CoefficientOffsets.drawn(1, 0.2, 0.4)


@dataclass(frozen=True)
class Smoothed:
    """A simulation and the smoother's estimate of it (DVL, no hydrodynamic model)."""

    sim: Simulation
    estimate: Estimate


def smoothed(sim: Simulation) -> Smoothed:
    options = EstimatorOptions(use_hydro=False, output_rate_hz=None)
    return Smoothed(sim, run_estimator(sim.sensor_data, sim.config, "isam2", options))


@pytest.fixture(scope="session")
def identification() -> Simulation:
    """The identification scenario (240 s), realistic sensors, truth offsets only."""
    return run_scenario("identification", seed=1, truth_offsets=OFFSETS, mismatch=False)


@pytest.fixture(scope="session")
def constant_speed() -> Simulation:
    """100 s at 0.5 m/s on one heading: damping excited at one speed only."""
    scenario = replace(
        get_scenario("identification"),
        name="constant-speed",
        base_duration_s=100.0,
        legs=lambda cycle: [
            Hold(duration_s=4.0, depth=4.0),
            Cruise(duration_s=200.0, speed=0.5, depth=4.0, heading_deg=0.0),
        ],
    )
    return run_scenario(scenario, seed=3, truth_offsets=OFFSETS, mismatch=False)


@pytest.fixture(scope="session")
def perfect_series() -> tuple[Simulation, MissionSeries]:
    """60 s of the identification scenario with perfect sensors, as a series built from the
    truth itself (velocity, rates, attitude and current on the grid)."""
    sim = run_scenario(
        "identification",
        seed=2,
        truth_offsets=OFFSETS,
        mismatch=False,
        perfect_sensors=True,
        duration_s=60.0,
    )
    series = mission_series(sim.sensor_data, sim.config, _truth_estimate(sim), window_s=1.0)
    truth = sim.truth.at(series.t_ns)
    return sim, replace(
        series,
        v_b=truth.v_b,
        omega_b=truth.omega_b,
        q_nb_wxyz=truth.q_nb_wxyz,
        c_n=truth.c_n,
    )


def _truth_estimate(sim: Simulation) -> Estimate:
    """The truth at the DVL instants as an estimate (the windows need keyframes on reports)."""
    assert sim.sensor_data.dvl is not None
    t = sim.sensor_data.dvl.t_ns
    truth = sim.truth.at(t)
    n = t.shape[0]
    eye = np.broadcast_to(np.eye(3) * 1e-6, (n, 3, 3)).copy()
    return Estimate(
        estimator="truth",
        t_ns=t,
        p_n=truth.p_n,
        q_nb_wxyz=truth.q_nb_wxyz,
        v_n=truth.v_n,
        v_b=truth.v_b,
        cov_p_n=eye,
        cov_v_n=eye,
        cov_theta_b=eye,
        c_n=truth.c_n,
        cov_c_n=eye,
    )
