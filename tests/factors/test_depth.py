"""Depth factor: lever-arm measurement model, Jacobians, NEES, and iSAM2 use."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from factors.depth import depth_factor
from factors.noise import RobustSpec
from factors.testing import check_factor_jacobians
from tests.factors.helpers import mean_nees_band, perturbed_pose, random_pose, solve_and_nees

POSE_KEY = gtsam.symbol_shorthand.X(0)
T_B_DEPTH = np.array([-0.4, 0.1, -0.3])
SIGMA = 0.01


def _sensor_depth(pose: gtsam.Pose3) -> float:
    """e_z^T (p_n + R_nb t_b_depth), metres down."""
    return float(pose.translation()[2] + (pose.rotation().matrix() @ T_B_DEPTH)[2])


def _values(pose: gtsam.Pose3) -> gtsam.Values:
    values = gtsam.Values()
    values.insert(POSE_KEY, pose)
    return values


def test_only_the_vertical_row_carries_the_error() -> None:
    pose = random_pose(np.random.default_rng(0))
    measured = 12.5
    factor = depth_factor(POSE_KEY, measured, t_b_depth=T_B_DEPTH, sigma=SIGMA)
    residual = _sensor_depth(pose) - measured
    whitened = factor.whitenedError(_values(pose))
    np.testing.assert_allclose(whitened, [0.0, 0.0, residual / SIGMA], rtol=1e-12)
    assert factor.error(_values(pose)) == pytest.approx(0.5 * (residual / SIGMA) ** 2, rel=1e-12)
    A, b = factor.linearize(_values(pose)).jacobian()
    assert not np.any(A[:2]) and not np.any(b[:2])


@pytest.mark.parametrize("robust", [None, RobustSpec.huber(), RobustSpec.cauchy()])
@pytest.mark.parametrize("offset", [1e-4, 0.5])
def test_jacobians(robust: RobustSpec | None, offset: float) -> None:
    rng = np.random.default_rng(1)
    pose = random_pose(rng)
    factor = depth_factor(
        POSE_KEY, _sensor_depth(pose) + offset, t_b_depth=T_B_DEPTH, sigma=0.05, robust=robust
    )
    check_factor_jacobians(factor, _values(pose))


def test_invalid_inputs_raise() -> None:
    with pytest.raises(ValueError, match="depth sigma"):
        depth_factor(POSE_KEY, 1.0, t_b_depth=T_B_DEPTH, sigma=0.0)
    with pytest.raises(ValueError, match="depth must be finite"):
        depth_factor(POSE_KEY, float("nan"), t_b_depth=T_B_DEPTH, sigma=0.1)


#: Small enough that the rotation-translation coupling of the Pose3 retraction
#: (about sigma_rot sigma_pos / 2) stays well below the depth sigma: the
#: scenario is then linear-Gaussian to good approximation.
PRIOR_SIGMAS = np.array([0.01, 0.01, 0.01, 0.2, 0.2, 0.2])
SEEDS = range(40)


def _depth_graph(seed: int, claimed_sigma: float):
    rng = np.random.default_rng(seed)
    truth = gtsam.Pose3(
        gtsam.Rot3.Ypr(rng.uniform(-np.pi, np.pi), *rng.uniform(-0.3, 0.3, size=2)),
        np.array([5.0, -3.0, 20.0]) + rng.normal(size=3),
    )
    graph = gtsam.NonlinearFactorGraph()
    graph.add(
        gtsam.PriorFactorPose3(
            POSE_KEY,
            perturbed_pose(truth, rng, PRIOR_SIGMAS),
            gtsam.noiseModel.Diagonal.Sigmas(PRIOR_SIGMAS),
        )
    )
    for _ in range(3):
        measured = _sensor_depth(truth) + SIGMA * rng.normal()
        graph.add(depth_factor(POSE_KEY, measured, t_b_depth=T_B_DEPTH, sigma=claimed_sigma))
    return graph, truth


def _depth_nees(seed: int, claimed_sigma: float) -> float:
    graph, truth = _depth_graph(seed, claimed_sigma)
    return solve_and_nees(
        graph, _values(truth.retract(np.full(6, 0.01))), _values(truth), [POSE_KEY]
    )


def test_nees_is_consistent() -> None:
    low, high = mean_nees_band(len(SEEDS), 6)
    assert low < np.mean([_depth_nees(seed, SIGMA) for seed in SEEDS]) < high


def test_nees_detects_an_understated_sigma() -> None:
    _, high = mean_nees_band(len(SEEDS), 6)
    assert np.mean([_depth_nees(seed, 0.3 * SIGMA) for seed in SEEDS]) > high


def test_isam2_with_zero_precision_rows_matches_batch() -> None:
    graph, truth = _depth_graph(0, SIGMA)
    initial = _values(truth.retract(np.full(6, 0.01)))
    params = gtsam.ISAM2Params()
    params.setRelinearizeThreshold(0.0)
    params.relinearizeSkip = 1
    isam = gtsam.ISAM2(params)
    isam.update(graph, initial)
    for _ in range(3):
        isam.update()
    batch = gtsam.LevenbergMarquardtOptimizer(graph, initial).optimize()
    incremental = isam.calculateEstimate().atPose3(POSE_KEY)
    np.testing.assert_allclose(
        incremental.localCoordinates(batch.atPose3(POSE_KEY)), np.zeros(6), atol=1e-6
    )
    np.testing.assert_allclose(
        isam.marginalCovariance(POSE_KEY),
        gtsam.Marginals(graph, batch).marginalCovariance(POSE_KEY),
        rtol=1e-4,
        atol=1e-10,
    )
