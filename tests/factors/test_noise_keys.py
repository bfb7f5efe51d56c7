"""Noise-model construction, robust kernels and the key layout."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from factors.keys import (
    DVL_SCALE_KEY,
    KeyframeKeys,
    VariableKind,
    copy_value,
    keyframe_index,
    model_scales_key,
    variable_dimension,
    variable_kind,
)
from factors.noise import RobustKernel, RobustSpec, diagonal_noise


def test_gaussian_noise_has_the_given_sigmas() -> None:
    noise = diagonal_noise(np.array([0.1, 0.2, 0.3]))
    assert not isinstance(noise, gtsam.noiseModel.Robust)
    np.testing.assert_allclose(noise.sigmas(), [0.1, 0.2, 0.3])
    assert diagonal_noise(np.ones(2), RobustSpec.none()).sigmas().tolist() == [1.0, 1.0]


@pytest.mark.parametrize(
    ("spec", "weight_at_10_sigma"),
    [
        (RobustSpec.huber(1.345), 1.345 / 10.0),
        (RobustSpec.cauchy(2.0), 1.0 / (1.0 + 100.0 / 4.0)),
        (RobustSpec.tukey(4.6851), 0.0),
        (RobustSpec.tukey(20.0), (1.0 - 100.0 / 400.0) ** 2),
    ],
)
def test_robust_kernels_reweight_large_errors(spec: RobustSpec, weight_at_10_sigma: float) -> None:
    noise = diagonal_noise(np.array([0.5]), spec)
    assert isinstance(noise, gtsam.noiseModel.Robust)
    np.testing.assert_allclose(noise.noise().sigmas(), [0.5])
    assert noise.weight(np.array([10.0])) == pytest.approx(weight_at_10_sigma, rel=1e-9)
    assert noise.weight(np.array([0.01])) == pytest.approx(1.0, abs=1e-4)


def test_invalid_noise_inputs_raise() -> None:
    with pytest.raises(ValueError, match="sigmas must be positive"):
        diagonal_noise(np.array([0.1, 0.0]))
    with pytest.raises(ValueError, match="huber kernel parameter"):
        RobustSpec(RobustKernel.HUBER, -1.0)


def test_keyframe_keys_follow_the_shorthand_layout() -> None:
    keys = KeyframeKeys.at(7)
    formatted = [gtsam.DefaultKeyFormatter(k) for k in (keys.pose, keys.velocity, keys.bias)]
    assert formatted == ["x7", "v7", "b7"]
    assert gtsam.DefaultKeyFormatter(keys.current) == "c7"
    assert gtsam.DefaultKeyFormatter(DVL_SCALE_KEY) == "s0"
    assert gtsam.DefaultKeyFormatter(model_scales_key(2)) == "m2"
    with pytest.raises(ValueError, match="model axis"):
        model_scales_key(3)


def test_variable_types_dimensions_and_keyframes_follow_the_symbols() -> None:
    keys = KeyframeKeys.at(4)
    layout = {
        keys.pose: (VariableKind.POSE, 6, 4),
        keys.velocity: (VariableKind.POINT, 3, 4),
        keys.bias: (VariableKind.BIAS, 6, 4),
        keys.current: (VariableKind.POINT, 3, 4),
        DVL_SCALE_KEY: (VariableKind.VECTOR, 1, None),
        model_scales_key(1): (VariableKind.VECTOR, 2, None),
    }
    for key, (kind, dimension, keyframe) in layout.items():
        assert (variable_kind(key), variable_dimension(key), keyframe_index(key)) == (
            kind,
            dimension,
            keyframe,
        )
    with pytest.raises(ValueError, match="q3 is not a navigation-graph variable"):
        variable_dimension(gtsam.Symbol("q", 3).key())


def test_copy_value_copies_every_variable_type() -> None:
    keys = KeyframeKeys.at(2)
    source = gtsam.Values()
    source.insert(keys.pose, gtsam.Pose3(gtsam.Rot3.Ypr(0.3, 0.1, -0.2), np.array([1.0, 2.0, 3.0])))
    source.insert(keys.velocity, np.array([0.5, -0.1, 0.0]))
    source.insert(keys.bias, gtsam.imuBias.ConstantBias(np.full(3, 0.01), np.full(3, 0.002)))
    source.insert(keys.current, np.array([0.2, 0.1, 0.0]))
    source.insert(DVL_SCALE_KEY, np.array([0.003]))
    source.insert(model_scales_key(0), np.array([1.1, 0.9]))
    target = gtsam.Values()
    for key in list(source.keys()):
        copy_value(source, target, key)
        assert variable_dimension(key) == source.zeroVectors().at(key).size
    assert target.equals(source, 0.0)
