"""Hydrodynamic process model (paper eq. 24): values and analytic Jacobian."""

from __future__ import annotations

import numpy as np
import pytest

from smoother.ekf.core import time_update
from smoother.ekf.hydrodynamic import HydrodynamicNoise, HydrodynamicProcess, thrust_from_inputs
from smoother.vehicle import HydrodynamicModel
from tests.ekf.conftest import state_for
from tests.ekf.fixtures import central_difference
from tests.vehicle_dynamics import body_acceleration, eta_dot
from tests.vehicle_fixtures import falcon_vehicle

NOISE = HydrodynamicNoise(
    linear_density=(0.05, 0.02, 0.03),
    angular_density=(0.1, 0.2, 0.1),
    gyro_bias_random_walk=1e-5,
    accel_bias_random_walk=1e-4,
)


def _process(extended: bool) -> HydrodynamicProcess:
    return HydrodynamicProcess(HydrodynamicModel(falcon_vehicle()), NOISE, extended=extended)


def _tau(seed: int) -> np.ndarray:
    model = HydrodynamicModel(falcon_vehicle())
    u = np.random.default_rng(seed).uniform(-80, 80, size=(1, model.thrusters.n))
    tau: np.ndarray = thrust_from_inputs(model, u)[0]
    return tau


@pytest.mark.parametrize("extended", [False, True])
@pytest.mark.parametrize("seed", range(4))
def test_step_jacobian_against_central_differences(extended: bool, seed: int) -> None:
    process = _process(extended)
    x = state_for(process.layout, 100 + seed)
    tau = _tau(seed)
    dt = 0.01 + 0.03 * seed
    _, F = process.step(x, tau, dt)
    fd = central_difference(lambda xx: process.step(xx, tau, dt)[0], x)
    np.testing.assert_allclose(F, fd, atol=1e-7)


@pytest.mark.parametrize("extended", [False, True])
def test_normalised_time_update_jacobian(extended: bool) -> None:
    process = _process(extended)
    lay = process.layout
    x = state_for(lay, 7)
    tau = _tau(7)

    def normalised_step(xx: np.ndarray) -> np.ndarray:
        x_next, _ = process.step(xx, tau, 0.01)
        x_next[lay.q] /= np.linalg.norm(x_next[lay.q])
        return x_next

    pred = time_update(process, x, np.eye(lay.n) * 1e-2, tau, 0.01, max_step_s=0.05)
    np.testing.assert_allclose(pred.F, central_difference(normalised_step, x), atol=1e-7)


def test_step_is_eq_24() -> None:
    process = _process(False)
    lay = process.layout
    model = process.model
    x = state_for(lay, 3)
    tau = _tau(3)
    T = 0.01
    x1, _ = process.step(x, tau, T)
    q, nu = x[lay.q], x[lay.v.start : lay.omega.stop]
    p_dot, q_dot = eta_dot(q, nu)
    nu_dot = model.nu_dot(nu, q, tau)
    np.testing.assert_allclose(x1[lay.p], x[lay.p] + T * p_dot, atol=1e-14)
    np.testing.assert_allclose(x1[lay.q], q + T * q_dot, atol=1e-14)
    np.testing.assert_allclose(x1[lay.v.start : lay.omega.stop], nu + T * nu_dot, atol=1e-14)
    np.testing.assert_allclose(x1[lay.a], body_acceleration(nu, nu_dot), atol=1e-14)
    assert lay.alpha is not None
    np.testing.assert_allclose(x1[lay.alpha], nu_dot[3:], atol=1e-14)


def test_noise_correlates_velocity_and_acceleration() -> None:
    process = _process(False)
    lay = process.layout
    dt = 0.01
    Q = process.noise(dt)
    q_lin = np.square([0.05, 0.02, 0.03])
    q_ang = np.square([0.1, 0.2, 0.1])
    np.testing.assert_allclose(np.diag(Q)[lay.v], dt * q_lin)
    np.testing.assert_allclose(np.diag(Q)[lay.omega], dt * q_ang)
    np.testing.assert_allclose(np.diag(Q)[lay.a], q_lin / dt)
    np.testing.assert_allclose(np.diag(Q[lay.v, lay.a]), q_lin)
    assert lay.alpha is not None
    np.testing.assert_allclose(np.diag(Q)[lay.alpha], q_ang / dt)
    np.testing.assert_allclose(np.diag(Q[lay.omega, lay.alpha]), q_ang)
    # the covariance of (T eps, eps) is positive semi-definite (rank 6)
    assert np.linalg.eigvalsh(Q)[0] > -1e-15
    assert np.count_nonzero(Q[lay.p]) == 0 and np.count_nonzero(Q[lay.q]) == 0


def test_thrust_from_inputs_is_eqs_20_to_23() -> None:
    model = HydrodynamicModel(falcon_vehicle())
    u = np.array([[90.0, 90.0, 90.0, 90.0, 0.0], [100.0, -100.0, 0.0, 0.0, 50.0]])
    tau = thrust_from_inputs(model, u)
    forces = model.thrusters.static_forces(u)
    np.testing.assert_allclose(tau, forces @ model.thrusters.allocation_b.T)
    # four horizontal thrusters at 90 % forward: 4 x 126.97 N x cos 45 deg of surge
    np.testing.assert_allclose(tau[0, 0], 4 * 126.97 / np.sqrt(2), rtol=1e-3)
