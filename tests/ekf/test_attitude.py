"""Quaternion helpers: values against smoother.rotations, Jacobians against differences."""

from __future__ import annotations

import numpy as np
import pytest

from smoother.ekf.attitude import quat_covariance_from_rotvec, quat_rate_matrix, rotvec_error_b
from smoother.ekf.kernels import d_rotate, normalise, output_moments, rotation
from smoother.ekf.layout import hydrodynamic_layout
from smoother.quaternions import multiply
from smoother.rotations import R_to_quat_wxyz, quat_wxyz_to_R, quat_wxyz_to_R_d_q, skew
from tests.ekf.fixtures import central_difference, random_quaternion
from tests.rotation_helpers import so3_exp

SEEDS = range(5)


def _rotvec_covariance(q: np.ndarray, cov_q: np.ndarray) -> np.ndarray:
    """``4 W^T cov_q W``: body rotation-vector covariance of a quaternion-component one."""
    W = quat_rate_matrix(q)
    cov_theta_b: np.ndarray = 4.0 * W.T @ cov_q @ W
    return cov_theta_b


@pytest.mark.parametrize("seed", SEEDS)
def test_rotation_matches_shared_rotations(seed: int) -> None:
    rng = np.random.default_rng(seed)
    q = random_quaternion(rng)
    np.testing.assert_allclose(rotation(q), quat_wxyz_to_R(q), atol=1e-14)
    a, b = rng.standard_normal(3), rng.standard_normal(3)
    np.testing.assert_allclose(skew(a) @ b, np.cross(a, b), atol=1e-14)


@pytest.mark.parametrize("seed", SEEDS)
def test_rotation_jacobians(seed: int) -> None:
    rng = np.random.default_rng(seed)
    # a non-unit quaternion: the polynomial map's derivative holds everywhere
    q = random_quaternion(rng) * 1.1
    v = rng.standard_normal(3)
    fd = central_difference(lambda qq: rotation(qq) @ v, q)
    np.testing.assert_allclose(d_rotate(q, v, 1.0), fd, atol=1e-8)
    np.testing.assert_allclose(
        d_rotate(q, v, 1.0), np.einsum("ijk,j->ik", quat_wxyz_to_R_d_q(q), v), atol=1e-12
    )
    fd_inv = central_difference(lambda qq: rotation(qq).T @ v, q)
    np.testing.assert_allclose(d_rotate(q, v, -1.0), fd_inv, atol=1e-8)


@pytest.mark.parametrize("seed", SEEDS)
def test_quat_rate_matrix_is_eq_28(seed: int) -> None:
    rng = np.random.default_rng(seed)
    q, omega = random_quaternion(rng), rng.standard_normal(3)
    W = quat_rate_matrix(q)
    np.testing.assert_allclose(W @ omega, multiply(q, np.r_[0.0, omega]), atol=1e-14)
    np.testing.assert_allclose(W.T @ W, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(W.T @ q, np.zeros(3), atol=1e-14)


@pytest.mark.parametrize("seed", SEEDS)
def test_normalisation_maps_the_covariance_through_its_jacobian(seed: int) -> None:
    rng = np.random.default_rng(seed)
    q = random_quaternion(rng) * 1.3
    x = np.r_[rng.standard_normal(2), q, rng.standard_normal(3)]
    A = rng.standard_normal((x.shape[0], x.shape[0]))
    P = A @ A.T
    J = np.eye(x.shape[0])
    J[2:6, 2:6] = central_difference(lambda qq: qq / np.linalg.norm(qq), q)
    x_n, P_n = x.copy(), P.copy()
    normalise(x_n, P_n, 2)
    np.testing.assert_allclose(x_n[2:6], q / np.linalg.norm(q), atol=1e-15)
    np.testing.assert_allclose(np.delete(x_n, range(2, 6)), np.delete(x, range(2, 6)))
    np.testing.assert_allclose(P_n, J @ P @ J.T, atol=1e-8)


@pytest.mark.parametrize("seed", SEEDS)
def test_rotvec_error_and_covariance_maps(seed: int) -> None:
    rng = np.random.default_rng(seed)
    q = random_quaternion(rng)
    dtheta = 0.05 * rng.standard_normal(3)
    q_true = R_to_quat_wxyz(quat_wxyz_to_R(q) @ so3_exp(dtheta))
    np.testing.assert_allclose(rotvec_error_b(q, q_true), dtheta, atol=1e-12)
    # small errors: q_true - q = 1/2 W(q) dtheta (first order)
    small = 1e-6 * rng.standard_normal(3)
    q_small = R_to_quat_wxyz(quat_wxyz_to_R(q) @ so3_exp(small))
    q_small *= np.sign(q_small @ q)
    np.testing.assert_allclose(q_small - q, 0.5 * quat_rate_matrix(q) @ small, atol=1e-11)
    A = rng.standard_normal((3, 3))
    cov = A @ A.T
    cov_q = quat_covariance_from_rotvec(q, cov)
    np.testing.assert_allclose(cov_q @ q, np.zeros(4), atol=1e-14)
    np.testing.assert_allclose(_rotvec_covariance(q, cov_q), cov, atol=1e-12)
    batch = rotvec_error_b(np.stack([q, q]), np.stack([q_true, -q_true]))
    np.testing.assert_allclose(batch, np.stack([dtheta, dtheta]), atol=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
def test_output_moments_against_central_differences(seed: int) -> None:
    """``v_n = R(q) v_b`` with ``J P J^T`` by differences of ``(v_b, q)``; attitude error
    covariance ``4 W^T P_qq W``."""
    rng = np.random.default_rng(seed)
    lay = hydrodynamic_layout(extended=False)
    x = rng.standard_normal(lay.n)
    x[lay.q] = random_quaternion(rng)
    A = rng.standard_normal((lay.n, lay.n))
    P = A @ A.T
    v_n, cov_v_n, cov_theta_b = output_moments(x, P, lay.v.start, lay.q.start)
    vq = np.r_[np.arange(lay.v.start, lay.v.stop), np.arange(lay.q.start, lay.q.stop)]
    J = central_difference(lambda z: quat_wxyz_to_R(z[3:] / np.linalg.norm(z[3:])) @ z[:3], x[vq])
    J_poly = central_difference(lambda z: rotation(z[3:]) @ z[:3], x[vq])
    np.testing.assert_allclose(v_n, quat_wxyz_to_R(x[lay.q]) @ x[lay.v], atol=1e-14)
    # the polynomial rotation's Jacobian: equal to the normalised one on the tangent space
    np.testing.assert_allclose(cov_v_n, J_poly @ P[np.ix_(vq, vq)] @ J_poly.T, atol=1e-7)
    tangent = np.eye(7)
    tangent[3:, 3:] -= np.outer(x[lay.q], x[lay.q])
    np.testing.assert_allclose(J_poly @ tangent, J @ tangent, atol=1e-7)
    expected = _rotvec_covariance(x[lay.q], P[lay.q, lay.q])
    np.testing.assert_allclose(cov_theta_b, expected, atol=1e-12)
