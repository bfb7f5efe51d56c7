"""Finite-difference check of a factor's linearisation (used by the factor tests).

For every key ``k`` of the factor and every tangent direction ``e_m`` of that
variable, the whitened error is differentiated by central differences through
the variable's retraction::

    J_k[:, m] = (w(x (+) step e_m) - w(x (-) step e_m)) / (2 step)

where ``w`` is the Gaussian-whitened error ``Sigma^{-1/2} (h(x) - z)`` and
``(+)`` is ``Values.retract`` (``Pose3``, ``Rot3``, ``ConstantBias``, vectors,
...). ``factor.linearize(values)`` must return ``A_k = sqrt(rho) J_k`` and
``b = -sqrt(rho) w``, where ``rho`` is the robust kernel's weight at the current
whitened error norm (1 without a robust kernel): GTSAM re-weights the whole
row block by ``sqrt(rho)`` and holds ``rho`` fixed in the linearisation.
"""

from __future__ import annotations

import gtsam
import numpy as np

from factors._linalg import FloatArray


def _gaussian_whitened_error(
    factor: gtsam.NoiseModelFactor, values: gtsam.Values, gaussian: gtsam.noiseModel.Base
) -> FloatArray:
    return np.asarray(gaussian.whiten(factor.unwhitenedError(values)), dtype=np.float64)


def _gaussian_part_and_weight(
    factor: gtsam.NoiseModelFactor, values: gtsam.Values
) -> tuple[gtsam.noiseModel.Base, float]:
    noise = factor.noiseModel()
    if isinstance(noise, gtsam.noiseModel.Robust):
        gaussian = noise.noise()
        whitened = _gaussian_whitened_error(factor, values, gaussian)
        return gaussian, float(noise.weight(whitened))
    return noise, 1.0


def numerical_jacobians(
    factor: gtsam.NoiseModelFactor, values: gtsam.Values, *, step: float = 1e-6
) -> list[FloatArray]:
    """Central-difference Jacobians of the Gaussian-whitened error, one per factor key."""
    gaussian, _ = _gaussian_part_and_weight(factor, values)
    jacobians: list[FloatArray] = []
    keys = list(factor.keys())
    for key in keys:
        dim = int(values.zeroVectors().at(key).size)
        columns = []
        for m in range(dim):
            delta = np.zeros(dim)
            delta[m] = step
            plus, minus = gtsam.VectorValues(), gtsam.VectorValues()
            plus.insert(key, delta)
            minus.insert(key, -delta)
            e_plus = _gaussian_whitened_error(factor, values.retract(plus), gaussian)
            e_minus = _gaussian_whitened_error(factor, values.retract(minus), gaussian)
            columns.append((e_plus - e_minus) / (2.0 * step))
        jacobians.append(np.column_stack(columns))
    return jacobians


def check_factor_jacobians(
    factor: gtsam.NoiseModelFactor,
    values: gtsam.Values,
    *,
    step: float = 1e-6,
    rtol: float = 1e-5,
    atol: float = 1e-6,
) -> None:
    """Raise AssertionError unless ``factor.linearize(values)`` matches central differences.

    Compares every key's block ``A_k`` and the right-hand side ``b`` with the
    numerical values described in the module docstring; ``atol`` is in whitened
    units. The message names the key and the largest deviation.
    """
    gaussian, weight = _gaussian_part_and_weight(factor, values)
    sqrt_weight = np.sqrt(weight)
    linear = factor.linearize(values)
    A, b = linear.jacobian()
    expected_b = -sqrt_weight * _gaussian_whitened_error(factor, values, gaussian)
    if not np.allclose(b, expected_b, rtol=rtol, atol=atol):
        raise AssertionError(
            f"linearized b {b} differs from -sqrt(rho) * whitened error {expected_b}"
        )
    column = 0
    keys = list(factor.keys())
    if list(linear.keys()) != keys:
        raise AssertionError(
            f"linearized keys {list(linear.keys())} differ from factor keys {keys}"
        )
    for key, numerical in zip(keys, numerical_jacobians(factor, values, step=step), strict=True):
        block = A[:, column : column + numerical.shape[1]]
        column += numerical.shape[1]
        expected = sqrt_weight * numerical
        if not np.allclose(block, expected, rtol=rtol, atol=atol):
            worst = float(np.max(np.abs(block - expected)))
            raise AssertionError(
                f"Jacobian of key {gtsam.DefaultKeyFormatter(key)} differs from central "
                f"differences by up to {worst:.3e}:\nanalytic\n{block}\nnumerical\n{expected}"
            )
