"""SE(3) interpolation of a trajectory: exact on a constant-twist path, covariances linear."""

from __future__ import annotations

import numpy as np

from smoother.estimate import Estimate
from smoother.mapping.pose import poses_at, so3_exp, so3_log
from smoother.rotations import R_to_quat_wxyz


def _helix(t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A constant body twist: 0.6 m/s forward, 0.2 m/s down, 0.1 rad/s yaw (a helix)."""
    rate, speed, sink = 0.1, 0.6, 0.2
    yaw = rate * t_s
    radius = speed / rate
    p = np.stack([radius * np.sin(yaw), radius * (1 - np.cos(yaw)), sink * t_s], axis=1)
    R = so3_exp(np.stack([0 * yaw, 0 * yaw, yaw], axis=1))
    return p, R


def test_constant_twist_is_interpolated_exactly() -> None:
    t_s = np.arange(0.0, 30.0, 1.0)
    p, R = _helix(t_s)
    n = t_s.size
    cov = np.tile(np.eye(3), (n, 1, 1)) * (1.0 + t_s)[:, None, None]
    estimate = Estimate(
        estimator="helix",
        t_ns=(t_s * 1e9).astype(np.int64),
        p_n=p,
        q_nb_wxyz=np.array([R_to_quat_wxyz(r) for r in R]),
        v_n=np.zeros((n, 3)),
        v_b=np.zeros((n, 3)),
        cov_p_n=cov,
        cov_v_n=cov,
        cov_theta_b=cov * 1e-4,
    )
    query = np.array([0.25, 3.5, 17.9, 29.0, 40.0])
    poses = poses_at(estimate, (query * 1e9).astype(np.int64))
    assert poses.inside.tolist() == [True, True, True, True, False]
    p_true, R_true = _helix(query[:4])
    np.testing.assert_allclose(poses.p_n, p_true, atol=1e-9)
    np.testing.assert_allclose(poses.R_nb, R_true, atol=1e-12)
    np.testing.assert_allclose(poses.cov_p_n[:, 0, 0], 1.0 + query[:4])


def test_so3_log_inverts_exp() -> None:
    phi = np.random.default_rng(2).normal(0.0, 1.0, (50, 3))
    phi *= np.minimum(1.0, 3.0 / np.linalg.norm(phi, axis=1))[:, None]  # angles below pi
    phi = np.vstack([phi, np.zeros((1, 3)), [[1e-9, 0.0, 0.0]]])
    np.testing.assert_allclose(so3_log(so3_exp(phi)), phi, atol=1e-9)
