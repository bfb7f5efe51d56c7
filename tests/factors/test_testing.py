"""The finite-difference Jacobian checker: it passes correct factors and catches wrong ones."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from factors.noise import RobustSpec, diagonal_noise
from factors.testing import check_factor_jacobians, numerical_jacobians
from tests.factors.helpers import random_pose

KEY_A, KEY_B = 1, 2


def _values(rng: np.random.Generator) -> gtsam.Values:
    values = gtsam.Values()
    values.insert(KEY_A, random_pose(rng))
    values.insert(KEY_B, random_pose(rng))
    return values


def _translation_factor(jacobian_scale: float, robust: RobustSpec | None) -> gtsam.CustomFactor:
    """``e = p_n(A) - p_n(B)``; ``D_e_dp(A) = R_A``; a wrong scale makes the Jacobian wrong."""

    def error(_: gtsam.CustomFactor, values: gtsam.Values, H: gtsam.JacobianVector | None):
        pose_a, pose_b = values.atPose3(KEY_A), values.atPose3(KEY_B)
        if H is not None:
            H[0] = np.hstack([np.zeros((3, 3)), jacobian_scale * pose_a.rotation().matrix()])
            H[1] = np.hstack([np.zeros((3, 3)), -pose_b.rotation().matrix()])
        return pose_a.translation() - pose_b.translation()

    return gtsam.CustomFactor(diagonal_noise(np.full(3, 0.3), robust), [KEY_A, KEY_B], error)


@pytest.mark.parametrize("robust", [None, RobustSpec.huber(), RobustSpec.cauchy(0.5)])
def test_correct_custom_factor_passes(robust: RobustSpec | None) -> None:
    values = _values(np.random.default_rng(3))
    check_factor_jacobians(_translation_factor(1.0, robust), values)


@pytest.mark.parametrize("robust", [None, RobustSpec.huber()])
def test_wrong_jacobian_is_reported_with_its_key(robust: RobustSpec | None) -> None:
    values = _values(np.random.default_rng(4))
    with pytest.raises(AssertionError, match="Jacobian of key 1 differs"):
        check_factor_jacobians(_translation_factor(1.01, robust), values)


def test_builtin_between_factor_passes_and_matches_numerical_blocks() -> None:
    rng = np.random.default_rng(5)
    values = _values(rng)
    factor = gtsam.BetweenFactorPose3(
        KEY_A, KEY_B, random_pose(rng), gtsam.noiseModel.Isotropic.Sigma(6, 0.1)
    )
    check_factor_jacobians(factor, values)
    blocks = numerical_jacobians(factor, values)
    assert [block.shape for block in blocks] == [(6, 6), (6, 6)]
