"""The truth integrator: its right-hand side, lag, interpolation and kinematic consistency."""

from __future__ import annotations

import numpy as np
import pytest

from smoother.errors import ScenarioError
from smoother.quaternions import slerp
from smoother.rotations import R_to_quat_wxyz, quat_wxyz_to_R
from smoother.simulate import Simulation
from smoother.simulate.mission import default_config
from smoother.simulate.scenarios import FIELD_MISMATCH
from smoother.simulate.truth import TruthDynamics
from smoother.thrusters import ThrusterBank
from smoother.vehicle import HydrodynamicModel, Mismatch
from tests.rotation_helpers import so3_exp
from tests.vehicle_dynamics import eta_dot


@pytest.fixture(scope="module")
def truth_model() -> HydrodynamicModel:
    vehicle = default_config().vehicle
    return HydrodynamicModel(vehicle, FIELD_MISMATCH.for_vehicle(vehicle))


def _random_state(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    q = R_to_quat_wxyz(so3_exp(rng.normal(0.0, 0.5, 3)))
    nu = rng.normal(0.0, [0.5, 0.3, 0.2, 0.1, 0.1, 0.4])
    forces = rng.uniform(-80.0, 80.0, 5)
    return q, nu, forces


@pytest.mark.parametrize("mismatch", [False, True])
def test_lean_dynamics_equal_the_vehicle_model(
    truth_model: HydrodynamicModel, mismatch: bool
) -> None:
    model = truth_model if mismatch else HydrodynamicModel(truth_model.vehicle, Mismatch())
    dynamics = TruthDynamics(model)
    rng = np.random.default_rng(11)
    for _ in range(20):
        q, nu, forces = _random_state(rng)
        c_n = rng.normal(0.0, 0.2, 3)
        R_nb = quat_wxyz_to_R(q)
        nu_r = nu - np.concatenate([R_nb.T @ c_n, np.zeros(3)])
        x = np.concatenate([rng.normal(0.0, 10.0, 3), q, nu])
        x_dot = np.array(
            dynamics.derivative(x.tolist(), forces.tolist(), c_n.tolist(), [0.0, 0.0, 0.0])
        )
        nu_r_dot = model.nu_dot(nu_r, q, model.thrust_tau(forces, nu_r))
        rate = np.concatenate([-np.cross(nu[3:], R_nb.T @ c_n), np.zeros(3)])
        assert np.allclose(x_dot[7:], nu_r_dot + rate, rtol=0.0, atol=1e-12)
        p_dot, q_dot = eta_dot(q, nu)
        assert np.allclose(x_dot[:3], p_dot, atol=1e-14)
        assert np.allclose(x_dot[3:7], q_dot, atol=1e-14)


def test_current_rate_term_is_the_rate_of_the_current_in_body_axes(
    truth_model: HydrodynamicModel,
) -> None:
    """``nu_dot - nu_r_dot = d/dt (R_bn c_n)``, checked by central differences in time."""
    dynamics = TruthDynamics(truth_model)
    rng = np.random.default_rng(12)
    q, nu, forces = _random_state(rng)
    x = np.concatenate([np.zeros(3), q, nu])
    c0, c_dot = np.array([0.15, -0.1, 0.0]), np.array([0.002, 0.001, 0.0])
    with_rate = np.array(
        dynamics.derivative(x.tolist(), forces.tolist(), c0.tolist(), c_dot.tolist())
    )
    without = np.array(dynamics.derivative(x.tolist(), forces.tolist(), [0.0] * 3, [0.0] * 3))
    nu_r = nu - np.concatenate([quat_wxyz_to_R(q).T @ c0, np.zeros(3)])
    nu_r_dot = truth_model.nu_dot(nu_r, q, truth_model.thrust_tau(forces, nu_r))
    h = 1e-6

    def current_b(sign: float) -> np.ndarray:
        q_t = x[3:7] + sign * h * with_rate[3:7]
        return quat_wxyz_to_R(q_t / np.linalg.norm(q_t)).T @ (c0 + sign * h * c_dot)

    numeric = (current_b(1.0) - current_b(-1.0)) / (2 * h)
    assert np.allclose(with_rate[7:10] - nu_r_dot[:3], numeric, atol=1e-8)
    assert not np.allclose(with_rate[7:10], without[7:10])


def test_thruster_forces_follow_the_exact_lag(full_transect: Simulation) -> None:
    truth = full_transect.truth
    vehicle = full_transect.config.vehicle
    model = HydrodynamicModel(vehicle, FIELD_MISMATCH.for_vehicle(vehicle))
    bank: ThrusterBank = model.thrusters
    assert np.all(bank.time_constants == pytest.approx(0.055))
    dt = (truth.t_ns[1] - truth.t_ns[0]) * 1e-9
    expected = bank.lag_step(
        truth.thruster_forces[:-1], bank.static_forces(truth.inputs[:-1]), float(dt)
    )
    assert np.abs(truth.thruster_forces[1:] - expected).max() < 1e-9
    # the lag matters: right after a command change the force is short of its target
    assert np.abs(truth.thruster_forces - bank.static_forces(truth.inputs)).max() > 1.0


def test_positions_integrate_the_velocities(full_transect: Simulation) -> None:
    truth = full_transect.truth
    dt = np.diff(truth.t_ns) * 1e-9
    assert np.all(dt == pytest.approx(0.005))  # 200 Hz integration
    trapezoid = np.cumsum(0.5 * (truth.v_n[1:] + truth.v_n[:-1]) * dt[:, None], axis=0)
    assert np.abs(truth.p_n[1:] - truth.p_n[0] - trapezoid).max() < 1e-3
    v_n = np.einsum("nij,nj->ni", np.array([quat_wxyz_to_R(q) for q in truth.q_nb_wxyz]), truth.v_b)
    assert np.abs(v_n - truth.v_n).max() < 1e-12


def test_truth_at_interpolates_and_refuses_outside_the_span(full_transect: Simulation) -> None:
    truth = full_transect.truth
    rows = truth.at(truth.t_ns[100:110])
    assert np.array_equal(rows.p_n, truth.p_n[100:110])
    assert np.allclose(rows.q_nb_wxyz, truth.q_nb_wxyz[100:110], atol=1e-12)
    middle = truth.at(truth.t_ns[100:101] + 2_500_000)
    assert np.allclose(middle.p_n[0], 0.5 * (truth.p_n[100] + truth.p_n[101]))
    assert np.array_equal(middle.inputs[0], truth.inputs[100])
    with pytest.raises(ScenarioError, match="outside the simulated span"):
        truth.at([truth.t_ns[-1] + 1])


def test_slerp_follows_the_geodesic() -> None:
    q0 = np.array([[1.0, 0.0, 0.0, 0.0]])
    q1 = R_to_quat_wxyz(so3_exp(np.array([0.0, 0.0, 1.0])))[None, :]
    half = slerp(q0, -q1, np.array([0.5]))  # the sign of q1 must not matter
    expected = R_to_quat_wxyz(so3_exp(np.array([0.0, 0.0, 0.5])))
    assert np.allclose(half[0] * np.sign(half[0, 0]), expected, atol=1e-12)
