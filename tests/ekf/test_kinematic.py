"""Kinematic process model (paper eq. 29): values and analytic Jacobian."""

from __future__ import annotations

import numpy as np
import pytest

from smoother.ekf.core import time_update
from smoother.ekf.kinematic import KinematicModel, KinematicNoise
from smoother.ekf.layout import kinematic_layout
from smoother.quaternions import multiply
from smoother.rotations import quat_wxyz_to_R
from tests.ekf.conftest import state_for
from tests.ekf.fixtures import central_difference

NOISE = KinematicNoise(
    jerk_density=0.3,
    angular_acceleration_density=0.2,
    gyro_bias_random_walk=1e-5,
    accel_bias_random_walk=1e-4,
)


@pytest.mark.parametrize("extended", [False, True])
@pytest.mark.parametrize("seed", range(4))
def test_step_jacobian_against_central_differences(extended: bool, seed: int) -> None:
    model = KinematicModel(NOISE, extended=extended)
    x = state_for(model.layout, seed)
    dt = 0.01 + 0.05 * seed
    _, F = model.step(x, None, dt)
    fd = central_difference(lambda xx: model.step(xx, None, dt)[0], x)
    np.testing.assert_allclose(F, fd, atol=1e-8)


@pytest.mark.parametrize("extended", [False, True])
def test_normalised_time_update_jacobian(extended: bool) -> None:
    """The F of the whole time update is the Jacobian of the normalised step (eq. 38)."""
    model = KinematicModel(NOISE, extended=extended)
    lay = model.layout
    x = state_for(lay, 11)
    P = np.eye(lay.n) * 1e-2

    def normalised_step(xx: np.ndarray) -> np.ndarray:
        x_next, _ = model.step(xx, None, 0.02)
        x_next[lay.q] /= np.linalg.norm(x_next[lay.q])
        return x_next

    pred = time_update(model, x, P, None, 0.02, max_step_s=0.05)
    np.testing.assert_allclose(pred.F, central_difference(normalised_step, x), atol=1e-8)
    np.testing.assert_allclose(np.linalg.norm(pred.x[lay.q]), 1.0, atol=1e-15)
    # the quaternion block stays tangent to the unit sphere
    np.testing.assert_allclose(pred.P[lay.q, lay.q] @ pred.x[lay.q], np.zeros(4), atol=1e-15)


def test_step_is_eq_29() -> None:
    lay = kinematic_layout(extended=False)
    model = KinematicModel(NOISE, extended=False)
    x = state_for(lay, 3)
    T = 0.01
    x1, _ = model.step(x, None, T)
    p, v, a, q, w = x[lay.p], x[lay.v], x[lay.a], x[lay.q], x[lay.omega]
    np.testing.assert_allclose(x1[lay.p], p + T * quat_wxyz_to_R(q) @ v, atol=1e-14)
    np.testing.assert_allclose(x1[lay.v], v + T * (a - np.cross(w, v)), atol=1e-14)
    np.testing.assert_allclose(x1[lay.a], a - T * np.cross(w, a), atol=1e-14)
    np.testing.assert_allclose(x1[lay.q], q + T / 2 * multiply(q, np.r_[0.0, w]), atol=1e-14)
    np.testing.assert_array_equal(x1[lay.omega], w)


def test_long_interval_is_sub_stepped() -> None:
    """A 0.2 s gap with 0.05 s steps equals four chained 0.05 s updates."""
    model = KinematicModel(NOISE, extended=True)
    lay = model.layout
    x = state_for(lay, 5)
    P = np.eye(lay.n) * 1e-3
    one = time_update(model, x, P, None, 0.2, max_step_s=0.05)
    xs, Ps, F = x, P, np.eye(lay.n)
    for _ in range(4):
        pred = time_update(model, xs, Ps, None, 0.05, max_step_s=0.05)
        xs, Ps, F = pred.x, pred.P, pred.F @ F
    np.testing.assert_allclose(one.x, xs, atol=1e-14)
    np.testing.assert_allclose(one.P, Ps, atol=1e-14)
    np.testing.assert_allclose(one.F, F, atol=1e-14)


def test_noise_is_T_Q() -> None:
    model = KinematicModel(NOISE, extended=True)
    lay = model.layout
    Q = model.noise(0.01)
    np.testing.assert_allclose(np.diag(Q)[lay.a], 0.01 * 0.3**2)
    np.testing.assert_allclose(np.diag(Q)[lay.omega], 0.01 * 0.2**2)
    assert lay.b_g is not None and lay.b_a is not None
    np.testing.assert_allclose(np.diag(Q)[lay.b_g], 0.01 * 1e-10)
    np.testing.assert_allclose(np.diag(Q)[lay.b_a], 0.01 * 1e-8)
    assert np.count_nonzero(Q[lay.p]) == 0 and np.count_nonzero(Q[lay.q]) == 0
