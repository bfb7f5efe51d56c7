"""Quaternion helpers: values against smoother.rotations, Jacobians against differences."""

from __future__ import annotations

import numpy as np
import pytest

from smoother.ekf.attitude import (
    cross,
    d_rotate_d_q,
    d_rotate_inverse_d_q,
    normalisation_jacobian,
    quat_covariance_from_rotvec,
    quat_rate_matrix,
    rotation_matrix,
    rotvec_covariance_from_quat,
    rotvec_error_b,
    skew3,
)
from smoother.rotations import (
    R_to_quat_wxyz,
    quat_multiply_wxyz,
    quat_omega_matrix,
    quat_wxyz_to_R,
    quat_wxyz_to_R_d_q,
    so3_exp,
)
from tests.ekf.fixtures import central_difference, random_quaternion

SEEDS = range(5)


@pytest.mark.parametrize("seed", SEEDS)
def test_rotation_matches_shared_rotations(seed: int) -> None:
    rng = np.random.default_rng(seed)
    q = random_quaternion(rng)
    np.testing.assert_allclose(rotation_matrix(q), quat_wxyz_to_R(q), atol=1e-14)
    a, b = rng.standard_normal(3), rng.standard_normal(3)
    np.testing.assert_allclose(cross(a, b), np.cross(a, b), atol=1e-14)
    np.testing.assert_allclose(skew3(a) @ b, np.cross(a, b), atol=1e-14)


@pytest.mark.parametrize("seed", SEEDS)
def test_rotation_jacobians(seed: int) -> None:
    rng = np.random.default_rng(seed)
    # a non-unit quaternion: the polynomial map's derivative holds everywhere
    q = random_quaternion(rng) * 1.1
    v = rng.standard_normal(3)
    fd = central_difference(lambda qq: rotation_matrix(qq) @ v, q)
    np.testing.assert_allclose(d_rotate_d_q(q, v), fd, atol=1e-8)
    np.testing.assert_allclose(
        d_rotate_d_q(q, v), np.einsum("ijk,j->ik", quat_wxyz_to_R_d_q(q), v), atol=1e-12
    )
    fd_inv = central_difference(lambda qq: rotation_matrix(qq).T @ v, q)
    np.testing.assert_allclose(d_rotate_inverse_d_q(q, v), fd_inv, atol=1e-8)


@pytest.mark.parametrize("seed", SEEDS)
def test_quat_rate_matrix_is_eq_28(seed: int) -> None:
    rng = np.random.default_rng(seed)
    q, omega = random_quaternion(rng), rng.standard_normal(3)
    W = quat_rate_matrix(q)
    np.testing.assert_allclose(W @ omega, quat_omega_matrix(omega) @ q, atol=1e-14)
    np.testing.assert_allclose(W @ omega, quat_multiply_wxyz(q, np.r_[0.0, omega]), atol=1e-14)
    np.testing.assert_allclose(W.T @ W, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(W.T @ q, np.zeros(3), atol=1e-14)


@pytest.mark.parametrize("seed", SEEDS)
def test_normalisation_jacobian(seed: int) -> None:
    q = random_quaternion(np.random.default_rng(seed)) * 1.3
    q_hat, J = normalisation_jacobian(q)
    np.testing.assert_allclose(np.linalg.norm(q_hat), 1.0)
    fd = central_difference(lambda qq: qq / np.linalg.norm(qq), q)
    np.testing.assert_allclose(J, fd, atol=1e-8)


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
    np.testing.assert_allclose(rotvec_covariance_from_quat(q, cov_q), cov, atol=1e-12)
    batch = rotvec_error_b(np.stack([q, q]), np.stack([q_true, -q_true]))
    np.testing.assert_allclose(batch, np.stack([dtheta, dtheta]), atol=1e-12)
