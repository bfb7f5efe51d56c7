"""AHRS heading and attitude factors: the model against the rotation, Jacobians of every
key against central differences (with and without the heading bias), and a bias that
the factor sees against an absolute heading."""

from __future__ import annotations

import math

import gtsam
import numpy as np
import pytest

from factors.attitude import (
    ahrs_attitude_factor,
    ahrs_heading_factor,
    so3_left_jacobian_inverse,
    yaw_of,
)
from factors.keys import AHRS_HEADING_BIAS_KEY, X, variable_dimension
from factors.testing import check_factor_jacobians
from tests.factors.helpers import random_pose, random_rotation

POSE = X(0)


def _values(pose: gtsam.Pose3, bias: float = 0.0) -> gtsam.Values:
    values = gtsam.Values()
    values.insert(POSE, pose)
    values.insert(AHRS_HEADING_BIAS_KEY, np.array([bias]))
    return values


def test_the_heading_bias_key_is_a_mission_wide_vector() -> None:
    assert variable_dimension(AHRS_HEADING_BIAS_KEY) == 1


def test_heading_residual_is_zero_for_the_mounted_sensor_with_its_bias() -> None:
    rng = np.random.default_rng(3)
    pose = random_pose(rng)
    R_b_s = random_rotation(rng, 0.3).matrix()
    bias = math.radians(3.0)
    measured = yaw_of(pose.rotation().matrix() @ R_b_s) + bias
    factor = ahrs_heading_factor(
        POSE, measured, R_b_s=R_b_s, sigma=0.01, bias_key=AHRS_HEADING_BIAS_KEY
    )
    assert factor.unwhitenedError(_values(pose, bias))[0] == pytest.approx(0.0, abs=1e-12)
    no_bias = ahrs_heading_factor(POSE, measured, R_b_s=R_b_s, sigma=0.01)
    assert no_bias.unwhitenedError(_values(pose))[0] == pytest.approx(-bias, abs=1e-12)


def test_heading_residual_wraps_across_pi() -> None:
    pose = gtsam.Pose3(gtsam.Rot3.Ypr(math.pi - 0.01, 0.0, 0.0), np.zeros(3))
    factor = ahrs_heading_factor(POSE, -math.pi + 0.01, R_b_s=np.eye(3), sigma=0.01)
    assert factor.unwhitenedError(_values(pose))[0] == pytest.approx(-0.02, abs=1e-9)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("with_bias", [False, True])
def test_heading_jacobians_match_central_differences(seed: int, with_bias: bool) -> None:
    rng = np.random.default_rng(seed)
    pose = random_pose(rng)
    R_b_s = random_rotation(rng, 0.5).matrix()
    factor = ahrs_heading_factor(
        POSE,
        float(rng.uniform(-3.0, 3.0)),
        R_b_s=R_b_s,
        sigma=0.02,
        bias_key=AHRS_HEADING_BIAS_KEY if with_bias else None,
    )
    check_factor_jacobians(factor, _values(pose, 0.05 * rng.normal()))


def test_attitude_residual_is_the_rotation_error_in_ned_axes() -> None:
    rng = np.random.default_rng(5)
    pose = random_pose(rng)
    R_b_s = random_rotation(rng, 0.3).matrix()
    bias = 0.04
    R_ns = gtsam.Rot3.Yaw(bias).matrix() @ pose.rotation().matrix() @ R_b_s
    factor = ahrs_attitude_factor(
        POSE, R_ns, R_b_s=R_b_s, sigmas=np.full(3, 0.01), bias_key=AHRS_HEADING_BIAS_KEY
    )
    np.testing.assert_allclose(factor.unwhitenedError(_values(pose, bias)), 0.0, atol=1e-12)
    tilted = gtsam.Rot3.Rx(0.02).matrix() @ R_ns  # the source reads 0.02 rad more about north
    factor = ahrs_attitude_factor(
        POSE, tilted, R_b_s=R_b_s, sigmas=np.full(3, 0.01), bias_key=AHRS_HEADING_BIAS_KEY
    )
    np.testing.assert_allclose(
        factor.unwhitenedError(_values(pose, bias)), [-0.02, 0.0, 0.0], atol=1e-12
    )


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("with_bias", [False, True])
def test_attitude_jacobians_match_central_differences(seed: int, with_bias: bool) -> None:
    rng = np.random.default_rng(10 + seed)
    pose = random_pose(rng)
    R_b_s = random_rotation(rng, 0.5).matrix()
    measured = random_rotation(rng, 0.2).matrix() @ pose.rotation().matrix() @ R_b_s
    factor = ahrs_attitude_factor(
        POSE,
        measured,
        R_b_s=R_b_s,
        sigmas=np.array([0.01, 0.01, 0.03]),
        bias_key=AHRS_HEADING_BIAS_KEY if with_bias else None,
    )
    check_factor_jacobians(factor, _values(pose, 0.05 * rng.normal()))


def test_the_inverse_left_jacobian_inverts_the_exponential_to_first_order() -> None:
    rng = np.random.default_rng(7)
    phi = 0.8 * rng.normal(size=3)
    d = 1e-7 * rng.normal(size=3)
    moved = gtsam.Rot3.Logmap(gtsam.Rot3.Expmap(d) * gtsam.Rot3.Expmap(phi))
    np.testing.assert_allclose(moved, phi + so3_left_jacobian_inverse(phi) @ d, atol=1e-12)


def test_a_bias_is_estimated_against_an_absolute_heading() -> None:
    """A pose held by a true heading prior and 40 biased AHRS headings: the bias is the
    offset, with the sigma the factors' noise gives."""
    rng = np.random.default_rng(1)
    true_bias, sigma = math.radians(3.0), math.radians(0.5)
    graph = gtsam.NonlinearFactorGraph()
    pose = gtsam.Pose3(gtsam.Rot3.Ypr(0.7, 0.01, -0.02), np.zeros(3))
    graph.add(gtsam.PriorFactorPose3(POSE, pose, gtsam.noiseModel.Isotropic.Sigma(6, 1e-4)))
    for _ in range(40):
        measured = yaw_of(pose.rotation().matrix()) + true_bias + sigma * rng.normal()
        graph.add(
            ahrs_heading_factor(
                POSE, measured, R_b_s=np.eye(3), sigma=sigma, bias_key=AHRS_HEADING_BIAS_KEY
            )
        )
    graph.add(
        gtsam.PriorFactorVector(
            AHRS_HEADING_BIAS_KEY, np.zeros(1), gtsam.noiseModel.Isotropic.Sigma(1, 0.2)
        )
    )
    result = gtsam.LevenbergMarquardtOptimizer(graph, _values(pose)).optimize()
    estimate = float(result.atVector(AHRS_HEADING_BIAS_KEY)[0])
    assert estimate == pytest.approx(true_bias, abs=4 * sigma / math.sqrt(40))
