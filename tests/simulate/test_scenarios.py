"""The scenarios do what they promise: the paper's transect, the survey, stretching, errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from smoother.config.loader import load_config
from smoother.config.packaged import packaged_vehicle_path
from smoother.errors import ScenarioError
from smoother.rotations import R_to_rpy, quat_wxyz_to_R
from smoother.simulate import Simulation, get_scenario, run_scenario
from smoother.simulate.controller import ThrusterInverse
from smoother.simulate.mission import default_config
from smoother.simulate.scenarios import Current
from smoother.thrusters import ThrusterBank


def _seconds(sim: Simulation) -> np.ndarray:
    return np.asarray((sim.truth.t_ns - sim.truth.t_ns[0]) * 1e-9, dtype=float)


def test_lake_transect_ends_45_m_north_40_m_west(full_transect: Simulation) -> None:
    sim = full_transect
    t = _seconds(sim)
    assert t[-1] == pytest.approx(220.0)
    north, east = sim.truth.p_n[-1, :2] - sim.truth.p_n[0, :2]
    assert north == pytest.approx(45.0, abs=3.0)
    assert east == pytest.approx(-40.0, abs=3.0)
    assert np.abs(sim.truth.p_n[:, 2] - 3.0).max() < 0.3  # a few metres deep
    assert np.abs(sim.truth.c_n).max() == 0.0  # no current


def test_lake_transect_creeps_backwards_near_200_s(full_transect: Simulation) -> None:
    t = _seconds(full_transect)
    surge = full_transect.truth.v_b[:, 0]
    backwards = t[surge < -0.03]
    assert backwards.size > 0
    assert backwards.min() > 190.0 and backwards.max() < 215.0
    assert surge[(t > 30.0) & (t < 150.0)].min() > 0.2  # cruising forwards before


def test_survey_has_its_current_and_dvl_outage(survey_start: Simulation) -> None:
    sim = survey_start
    speed = np.linalg.norm(sim.truth.c_n, axis=1)
    assert np.mean(speed) == pytest.approx(0.2, abs=0.03)
    assert np.ptp(speed) > 0.01  # slowly varying
    # over ground the vehicle holds its line: the current shows as through-water sway
    R_bn = np.transpose([quat_wxyz_to_R(q) for q in sim.truth.q_nb_wxyz[::200]], (0, 2, 1))
    v_r = sim.truth.v_b[::200] - np.einsum("nij,nj->ni", R_bn, sim.truth.c_n[::200])
    assert np.abs(v_r[:, 1]).max() > 0.1
    dvl = sim.sensor_data.dvl
    assert dvl is not None
    t_dvl = (dvl.t_ns - sim.truth.t_ns[0]) * 1e-9
    assert not np.any((t_dvl >= 420.0) & (t_dvl < 480.0))
    assert np.any((t_dvl > 400.0) & (t_dvl < 420.0)) and np.any(t_dvl > 480.0)
    assert [420.0, 480.0] in sim.info["dvl"]["outage_segments_s"]
    north = sim.truth.p_n[:, 0]
    assert north.max() > 140.0  # the first 150 m line


def test_duration_stretches_by_repeating_legs_and_outages() -> None:
    survey = get_scenario("survey")
    assert len(survey.plan(4 * 3600.0)) > 3 * len(survey.plan(1800.0))
    outages = survey.outages(3600.0)
    assert outages == ((420.0, 480.0), (1250.0, 1370.0), (2220.0, 2280.0), (3050.0, 3170.0))
    transect = get_scenario("lake-transect")
    assert len(transect.plan(600.0)) > len(transect.plan(220.0))


def test_extra_outages_apply_even_with_perfect_sensors() -> None:
    sim = run_scenario(
        "lake-transect", seed=1, duration_s=30.0, perfect_sensors=True, dvl_outages_s=[(10, 20)]
    )
    dvl = sim.sensor_data.dvl
    assert dvl is not None
    t = (dvl.t_ns - sim.truth.t_ns[0]) * 1e-9
    assert not np.any((t >= 10.0) & (t < 20.0)) and np.any(t > 20.0)


def test_a_scenario_object_runs_with_its_own_current() -> None:
    """A registered scenario with a constant current instead of its turning one."""
    steady = dataclasses.replace(
        get_scenario("survey"), current=Current(speed=0.2, towards_deg=60.0)
    )
    sim = run_scenario(steady, seed=2, duration_s=20.0, perfect_sensors=True)
    expected = 0.2 * np.array([np.cos(np.deg2rad(60.0)), np.sin(np.deg2rad(60.0))])
    np.testing.assert_allclose(sim.truth.c_n[:, :2], np.tile(expected, (len(sim.truth.c_n), 1)))
    assert sim.info["current"] == steady.current.to_json()


def test_no_mismatch_means_the_navigation_model() -> None:
    sim = run_scenario("lake-transect", seed=1, duration_s=5.0, mismatch=False)
    assert sim.info["mismatch"]["thruster_time_constant_s"] is None
    assert np.abs(np.array(sim.info["mismatch"]["added_mass_offdiag"])).max() == 0.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"name": "moon-landing", "seed": 1}, "unknown scenario 'moon-landing'"),
        ({"name": "survey", "seed": 1, "duration_s": -5.0}, "duration must be a positive"),
        ({"name": "survey", "seed": -1}, "seed must be a non-negative integer"),
        ({"name": "survey", "seed": 1, "dvl_outages_s": [(5.0, 2.0)]}, "DVL outage"),
    ],
)
def test_bad_options_raise_scenario_errors(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ScenarioError, match=message):
        run_scenario(**kwargs)  # type: ignore[arg-type]


def test_thruster_inverse_inverts_the_force_curve() -> None:
    bank = ThrusterBank(default_config().vehicle.thrusters)
    inverse = ThrusterInverse(bank)
    forces = np.array([-100.0, -3.0, 0.0, 12.5, 126.0])
    assert np.allclose(bank.static_forces(inverse.inputs(forces)), forces, atol=0.05)
    assert np.allclose(inverse.inputs(np.full(5, 1e4)), 90.0)  # saturated at 90 %


def test_a_fully_actuated_vehicle_flies_level() -> None:
    """The BlueROV2 Heavy (8 thrusters, weak righting moment) holds roll and pitch too."""
    config = load_config(packaged_vehicle_path("bluerov2-heavy"))
    sim = run_scenario("lake-transect", seed=2, config=config, perfect_sensors=True)
    north, east = sim.truth.p_n[-1, :2]
    assert north == pytest.approx(45.0, abs=3.0) and east == pytest.approx(-40.0, abs=3.0)
    roll_pitch = np.array([R_to_rpy(quat_wxyz_to_R(q))[:2] for q in sim.truth.q_nb_wxyz[::50]])
    assert np.abs(roll_pitch).max() < np.deg2rad(5.0)
    assert np.abs(sim.truth.inputs).max() <= 1.0  # normalised T200 inputs
