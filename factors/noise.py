"""Noise models: diagonal Gaussian, optionally wrapped in a robust M-estimator.

A robust kernel replaces the quadratic loss of the whitened error norm ``r`` by
a loss that grows more slowly for large ``r`` (GTSAM ``noiseModel.Robust``,
iteratively re-weighted least squares with weight ``w(r)``):

- Huber (``k``): quadratic for ``r <= k``, linear beyond; ``w = min(1, k / r)``.
- Cauchy (``k``): ``k^2/2 log(1 + r^2/k^2)``; ``w = 1 / (1 + r^2/k^2)``.
- Tukey (``c``): bounded loss, ``w = (1 - r^2/c^2)^2`` for ``r <= c``, else 0
  (the measurement is ignored).

The parameter is in units of the whitened error (sigmas). The classic values
1.345 (Huber), 2.3849 (Cauchy) and 4.6851 (Tukey) keep 95 % efficiency on
Gaussian data.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import gtsam
import numpy as np

from factors._linalg import FloatArray, positive


class RobustKernel(Enum):
    """Which loss the noise model applies to the whitened error norm."""

    NONE = "none"
    HUBER = "huber"
    CAUCHY = "cauchy"
    TUKEY = "tukey"


@dataclass(frozen=True)
class RobustSpec:
    """A robust kernel and its parameter (whitened units, i.e. sigmas).

    ``parameter`` is ignored for :attr:`RobustKernel.NONE`. Build with the named
    constructors to get the conventional 95 %-efficiency parameters.
    """

    kernel: RobustKernel = RobustKernel.NONE
    parameter: float = 1.0

    def __post_init__(self) -> None:
        positive(self.parameter, f"robust {self.kernel.value} kernel parameter")

    @classmethod
    def none(cls) -> RobustSpec:
        """Plain Gaussian (quadratic loss)."""
        return cls(RobustKernel.NONE)

    @classmethod
    def huber(cls, k: float = 1.345) -> RobustSpec:
        """Huber kernel with threshold ``k`` sigmas."""
        return cls(RobustKernel.HUBER, k)

    @classmethod
    def cauchy(cls, k: float = 2.3849) -> RobustSpec:
        """Cauchy kernel with scale ``k`` sigmas."""
        return cls(RobustKernel.CAUCHY, k)

    @classmethod
    def tukey(cls, c: float = 4.6851) -> RobustSpec:
        """Tukey biweight kernel with cut-off ``c`` sigmas."""
        return cls(RobustKernel.TUKEY, c)


def _m_estimator(spec: RobustSpec) -> gtsam.noiseModel.mEstimator.Base:
    estimators = gtsam.noiseModel.mEstimator
    if spec.kernel is RobustKernel.HUBER:
        return estimators.Huber.Create(spec.parameter)
    if spec.kernel is RobustKernel.CAUCHY:
        return estimators.Cauchy.Create(spec.parameter)
    return estimators.Tukey.Create(spec.parameter)


def diagonal_noise(sigmas: FloatArray, robust: RobustSpec | None = None) -> gtsam.noiseModel.Base:
    """Diagonal Gaussian noise with standard deviations ``sigmas`` (measurement units).

    Wrapped in ``noiseModel.Robust`` unless ``robust`` is ``None`` or
    :attr:`RobustKernel.NONE`.
    """
    sigma_array = np.asarray(sigmas, dtype=np.float64).reshape(-1)
    if sigma_array.size == 0 or not np.all(np.isfinite(sigma_array) & (sigma_array > 0.0)):
        raise ValueError(f"noise sigmas must be positive and finite, got {sigma_array}")
    return robustify(gtsam.noiseModel.Diagonal.Sigmas(sigma_array), robust)


def robustify(gaussian: gtsam.noiseModel.Base, robust: RobustSpec | None) -> gtsam.noiseModel.Base:
    """``gaussian`` wrapped in the robust kernel of ``robust`` (unchanged for none)."""
    if robust is None or robust.kernel is RobustKernel.NONE:
        return gaussian
    return gtsam.noiseModel.Robust.Create(_m_estimator(robust), gaussian)
