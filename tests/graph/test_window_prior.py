"""The joint Gaussian prior a closed window leaves: value at its mean, Jacobians, information."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from factors.keys import DVL_BORESIGHT_KEY, DVL_SCALE_KEY, KeyframeKeys, model_scales_key
from factors.testing import check_factor_jacobians
from smoother.graph.window_prior import joint_gaussian_prior


def _values(rng: np.random.Generator) -> tuple[list[int], gtsam.Values]:
    keys = KeyframeKeys.at(7)
    values = gtsam.Values()
    values.insert(keys.pose, gtsam.Pose3(gtsam.Rot3.Expmap(rng.normal(size=3)), rng.normal(size=3)))
    values.insert(keys.velocity, rng.normal(size=3))
    values.insert(keys.bias, gtsam.imuBias.ConstantBias(rng.normal(size=3), rng.normal(size=3)))
    values.insert(keys.current, rng.normal(size=3))
    values.insert(model_scales_key(0), 1.0 + 0.1 * rng.normal(size=2))
    values.insert(DVL_SCALE_KEY, 0.01 * rng.normal(size=1))
    values.insert(DVL_BORESIGHT_KEY, gtsam.Rot3.Expmap(0.05 * rng.normal(size=3)))
    order = [
        keys.pose,
        keys.velocity,
        keys.bias,
        keys.current,
        model_scales_key(0),
        DVL_SCALE_KEY,
        DVL_BORESIGHT_KEY,
    ]
    return order, values


@pytest.fixture
def prior() -> tuple[gtsam.CustomFactor, gtsam.Values, np.ndarray, np.random.Generator]:
    rng = np.random.default_rng(3)
    keys, mean = _values(rng)
    A = rng.normal(size=(24, 24))
    information = A.T @ A + 0.1 * np.eye(24)
    return joint_gaussian_prior(keys, mean, information), mean, information, rng


def test_zero_at_the_mean_and_the_information_is_the_given_one(prior):
    factor, mean, information, _ = prior
    assert np.allclose(factor.unwhitenedError(mean), 0.0)
    A, _ = factor.linearize(mean).jacobian()
    np.testing.assert_allclose(A.T @ A, information, rtol=1e-9, atol=1e-9)


def test_jacobians_match_central_differences_away_from_the_mean(prior):
    factor, mean, _, rng = prior
    delta = gtsam.VectorValues()
    for key in list(factor.keys()):
        delta.insert(key, 0.3 * rng.normal(size=mean.zeroVectors().at(key).size))
    check_factor_jacobians(factor, mean.retract(delta), rtol=1e-5, atol=1e-5)
    check_factor_jacobians(factor, mean, rtol=1e-5, atol=1e-5)


def test_dimension_mismatch_is_refused(prior):
    _, mean, information, _ = prior
    keys = list(prior[0].keys())
    with pytest.raises(ValueError, match="dimensional"):
        joint_gaussian_prior(keys[:-1], mean, information)
