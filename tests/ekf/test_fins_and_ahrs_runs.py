"""The hydrodynamic EKF of a fin-steered vehicle (its step's Jacobian with the fins' forces)
and both EKFs with an AHRS as the heading source, on simulated recordings."""

from __future__ import annotations

import numpy as np
import pytest

from smoother.config import load_config
from smoother.config.packaged import packaged_vehicle_path
from smoother.ekf.estimators import run_ekf
from smoother.ekf.fins import FinnedHydrodynamicProcess, held_inputs
from smoother.ekf.settings import EkfSettings, FilterKind
from smoother.quaternions import yaw
from smoother.simulate import Simulation, run_scenario
from smoother.simulate.recording_options import HeadingTopics, Recording
from smoother.streams import FinAngles, ThrusterInputs
from smoother.vehicle import HydrodynamicModel
from tests.ekf.conftest import state_for
from tests.ekf.fixtures import central_difference
from tests.ekf.test_hydrodynamic import NOISE

REMUS = load_config(packaged_vehicle_path("remus100")).vehicle


@pytest.mark.parametrize("extended", [False, True])
@pytest.mark.parametrize("seed", range(3))
def test_the_finned_step_jacobian_matches_central_differences(extended: bool, seed: int) -> None:
    model = HydrodynamicModel(REMUS)
    process = FinnedHydrodynamicProcess(model, NOISE, extended=extended)
    x = state_for(process.layout, 200 + seed)
    x[process.layout.v.start] = 1.2 + 0.2 * seed  # forward through the water
    rng = np.random.default_rng(seed)
    thrusters = ThrusterInputs(t_ns=np.array([10], dtype=np.int64), u=np.array([[60.0]]))
    fins = FinAngles(t_ns=np.array([0], dtype=np.int64), angle=rng.uniform(-0.2, 0.2, (1, 4)))
    held = held_inputs(model, thrusters, fins)[0]
    assert held.shape == (10,)
    _, F = process.step(x, held, 0.02)
    np.testing.assert_allclose(
        F, central_difference(lambda xx: process.step(xx, held, 0.02)[0], x), atol=1e-7
    )


def test_fin_inputs_are_held_from_their_latest_sample() -> None:
    model = HydrodynamicModel(REMUS)
    thrusters = ThrusterInputs(t_ns=np.array([5, 15, 25], dtype=np.int64), u=np.full((3, 1), 50.0))
    fins = FinAngles(
        t_ns=np.array([10, 20], dtype=np.int64), angle=np.array([[0.1] * 4, [0.2] * 4])
    )
    held = held_inputs(model, thrusters, fins)
    np.testing.assert_allclose(held[:, 6], [0.0, 0.1, 0.2])


@pytest.fixture(scope="module")
def torpedo() -> Simulation:
    """40 s of the torpedo survey: AHRS, no magnetometer, fins."""
    return run_scenario("torpedo-survey", seed=3, duration_s=40.0)


def _yaw_rms_deg(sim: Simulation, t_ns: np.ndarray, q: np.ndarray) -> float:
    difference = yaw(q) - yaw(sim.truth.at(t_ns).q_nb_wxyz)
    return float(np.degrees(np.sqrt(np.mean(np.angle(np.exp(1j * difference)) ** 2))))


@pytest.mark.parametrize("kind", list(FilterKind))
def test_extended_filters_take_the_heading_from_the_ahrs(
    torpedo: Simulation, kind: FilterKind
) -> None:
    estimate = run_ekf(
        torpedo.sensor_data,
        torpedo.config,
        EkfSettings(kind=kind, extended=True, use_dvl=True, gate_probability=0.9999),
    )
    assert estimate.summary["heading_source"] == "ahrs"
    assert estimate.summary["innovations"]["ahrs"]["fused"] > 0
    inside = estimate.t_ns <= torpedo.truth.t_ns[-1]
    t, p_n = estimate.t_ns[inside], estimate.p_n[inside]
    assert _yaw_rms_deg(torpedo, t, estimate.q_nb_wxyz[inside]) < 0.3
    truth = torpedo.truth.at(t)
    assert np.sqrt(np.mean(np.sum((p_n[:, :2] - truth.p_n[:, :2]) ** 2, axis=1))) < 1.0


def test_the_paper_mode_has_no_ahrs() -> None:
    sim = run_scenario(
        "lake-transect", seed=2, duration_s=20.0, recording=Recording(heading=HeadingTopics.AHRS)
    )
    estimate = run_ekf(sim.sensor_data, sim.config, EkfSettings(kind=FilterKind.KINEMATIC))
    assert estimate.summary["heading_source"] == "none"
    assert "ahrs" not in estimate.innovations
