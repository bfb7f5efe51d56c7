"""Relative nav-frame position factor (terrain loop closure): error, Jacobians, solution."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from factors.noise import RobustSpec
from factors.relative_position import relative_position_factor
from factors.testing import check_factor_jacobians
from tests.factors.helpers import random_pose

X = gtsam.symbol_shorthand.X
HORIZONTAL = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
ACROSS = np.array([[np.cos(0.4), np.sin(0.4), 0.0]])
COV_2D = np.array([[0.04, 0.01], [0.01, 0.09]])


def _values(*poses: gtsam.Pose3) -> gtsam.Values:
    values = gtsam.Values()
    for k, pose in enumerate(poses):
        values.insert(X(k), pose)
    return values


def test_error_is_the_nav_frame_difference_minus_the_measurement() -> None:
    rng = np.random.default_rng(3)
    a, b = random_pose(rng), random_pose(rng)
    z = np.array([1.0, -2.0, 0.5])
    factor = relative_position_factor(X(0), X(1), z, directions=HORIZONTAL, covariance=COV_2D)
    expected = (b.translation() - a.translation() - z)[:2]
    np.testing.assert_allclose(factor.unwhitenedError(_values(a, b)), expected, atol=1e-12)
    whitened = np.linalg.solve(np.linalg.cholesky(COV_2D), expected)
    assert factor.error(_values(a, b)) == pytest.approx(0.5 * whitened @ whitened, rel=1e-9)


@pytest.mark.parametrize("robust", [None, RobustSpec.huber(2.0), RobustSpec.cauchy(3.0)])
@pytest.mark.parametrize(
    ("directions", "covariance"),
    [(HORIZONTAL, COV_2D), (ACROSS, np.array([[0.01]])), (np.eye(3), np.diag([0.04, 0.04, 0.01]))],
)
def test_jacobians(
    robust: RobustSpec | None, directions: np.ndarray, covariance: np.ndarray
) -> None:
    rng = np.random.default_rng(4)
    a, b = random_pose(rng), random_pose(rng)
    z = b.translation() - a.translation() + rng.normal(scale=0.3, size=3)
    factor = relative_position_factor(
        X(0), X(1), z, directions=directions, covariance=covariance, robust=robust
    )
    check_factor_jacobians(factor, _values(a, b))


def test_one_direction_moves_the_pose_only_along_it() -> None:
    """A closure along ``ACROSS`` pulls pose 1 onto the measurement along that direction and
    leaves the perpendicular direction where its prior holds it."""
    a = gtsam.Pose3(gtsam.Rot3.Yaw(0.3), np.zeros(3))
    b = gtsam.Pose3(gtsam.Rot3.Yaw(-1.2), np.array([10.0, 5.0, 2.0]))
    z = np.array([12.0, 3.0, 2.0])
    graph = gtsam.NonlinearFactorGraph()
    prior = gtsam.noiseModel.Isotropic.Sigma(6, 1e-6)
    loose = gtsam.noiseModel.Isotropic.Sigma(6, 10.0)
    graph.add(gtsam.PriorFactorPose3(X(0), a, prior))
    graph.add(gtsam.PriorFactorPose3(X(1), b, loose))
    graph.add(
        relative_position_factor(X(0), X(1), z, directions=ACROSS, covariance=np.array([[1e-4]]))
    )
    solved = gtsam.GaussNewtonOptimizer(graph, _values(a, b)).optimize().atPose3(X(1))
    moved = solved.translation() - b.translation()
    u = ACROSS[0]
    assert u @ (solved.translation() - z) == pytest.approx(0.0, abs=1e-3)
    assert np.linalg.norm(moved - (u @ moved) * u) < 1e-3


def test_invalid_inputs_raise() -> None:
    with pytest.raises(ValueError, match="positive definite"):
        relative_position_factor(
            X(0), X(1), np.zeros(3), directions=HORIZONTAL, covariance=np.full((2, 2), np.nan)
        )
    with pytest.raises(ValueError, match="directions"):
        relative_position_factor(
            X(0), X(1), np.zeros(3), directions=np.ones((2, 2)), covariance=np.eye(2)
        )
