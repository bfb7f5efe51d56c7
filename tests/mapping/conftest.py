"""A short simulated survey over terrain, on disk once per session: the A50 message with beam
ranges, and an estimate made from the truth plus a known drift."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from smoother.bag import read_mission
from smoother.config.loader import load_config
from smoother.estimate import Estimate
from smoother.simulate import DvlMessage, run_scenario
from smoother.simulate.mission import Simulation
from smoother.simulate.recording import write_mission
from smoother.simulate.scenarios import get_scenario
from smoother.simulate.seabed import Seabed

#: Long enough for the first cross line to cross the four lines.
DURATION_S = 650.0


def drifting_estimate(sim: Simulation, drift: Callable[[np.ndarray], np.ndarray]) -> Estimate:
    """The truth at 10 Hz with ``drift(t_s)`` (N, 3) m added to the position."""
    truth = sim.truth
    rows = np.arange(0, len(truth), 20)
    t_ns = truth.t_ns[rows]
    n = rows.size
    return Estimate(
        estimator="drift",
        t_ns=t_ns,
        p_n=truth.p_n[rows] + drift((t_ns - t_ns[0]) * 1e-9),
        q_nb_wxyz=truth.q_nb_wxyz[rows],
        v_n=truth.v_n[rows],
        v_b=truth.v_b[rows],
        cov_p_n=np.tile(np.diag([0.04, 0.04, 1e-4]), (n, 1, 1)),
        cov_v_n=np.tile(np.eye(3) * 1e-4, (n, 1, 1)),
        cov_theta_b=np.tile(np.eye(3) * 1e-6, (n, 1, 1)),
    )


def metre_drift(t_s: np.ndarray) -> np.ndarray:
    """A drift of a few metres over the mission, turning."""
    return np.stack([0.004 * t_s, -0.003 * t_s + 0.5 * np.sin(t_s / 200.0), 0.0 * t_s], axis=1)


@pytest.fixture(scope="session")
def survey_on_disk(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("seabed") / "sim"
    write_mission(
        folder, "seabed-survey", seed=1, duration_s=DURATION_S, dvl_message=DvlMessage.A50
    )
    return folder


@pytest.fixture(scope="session")
def survey(survey_on_disk: Path) -> Simulation:
    """The in-memory twin of the recording (same seed and options)."""
    return run_scenario("seabed-survey", seed=1, duration_s=DURATION_S, dvl_message=DvlMessage.A50)


@pytest.fixture(scope="session")
def flat_survey() -> Simulation:
    scenario = dataclasses.replace(get_scenario("seabed-survey"), seabed=Seabed(depth=20.0))
    return run_scenario(scenario, seed=1, duration_s=DURATION_S, dvl_message=DvlMessage.A50)


def read_recording(folder: Path):
    config = load_config(folder / "config.toml")
    return read_mission([folder / "mission"], config), config
