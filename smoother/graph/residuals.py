"""Measurement residuals at the smoothed solution (DVL and magnetometer).

For each fused measurement ``y`` with model ``h`` and noise sigma ``sigma``:
``residual = y - h(x_hat)`` in the measurement's unit (DVL: m/s in the DVL
frame; magnetometer: rad, the yaw (wrapped) or the two tangent components of
the field direction), ``whitened = residual / sigma`` and
``nis = |whitened|^2``. These are residuals against the *smoothed* state, which
the measurement itself helped to form, so their spread is somewhat below
``sigma``; a report whose whitened norm exceeds ``outlier_threshold`` is
flagged (:attr:`smoother.estimate.InnovationStatus.GATED`): the robust kernel
down-weighted it in the solution.
"""

from __future__ import annotations

from typing import cast

import gtsam
import numpy as np
from numpy.typing import NDArray

from smoother.estimate import InnovationLog, InnovationStatus
from smoother.graph.incremental import FactorIndex

FloatArray = NDArray[np.float64]


def _gaussian_sigmas(factor: gtsam.NoiseModelFactor) -> FloatArray:
    noise = factor.noiseModel()
    if isinstance(noise, gtsam.noiseModel.Robust):
        noise = noise.noise()
    return np.asarray(noise.sigmas(), dtype=np.float64)


def residual_log(
    sensor: str,
    graph: gtsam.NonlinearFactorGraph,
    *,
    values: gtsam.Values,
    index: FactorIndex,
    keyframes_ns: NDArray[np.int64],
    outlier_threshold: float,
) -> InnovationLog:
    """The residual log of the factors ``index`` (one kind) at ``values``."""
    rows = index.graph_index.tolist()
    dim = int(graph.at(rows[0]).dim()) if rows else 1
    residual = np.empty((len(rows), dim))
    sigma = np.empty((len(rows), dim))
    for out, row in enumerate(rows):
        factor = cast(gtsam.NoiseModelFactor, graph.at(row))
        residual[out] = -np.asarray(factor.unwhitenedError(values), dtype=np.float64)
        sigma[out] = _gaussian_sigmas(factor)
    whitened = residual / sigma
    nis = np.einsum("ij,ij->i", whitened, whitened)
    status = np.where(
        nis > outlier_threshold**2, InnovationStatus.GATED, InnovationStatus.FUSED
    ).astype(np.int8)
    return InnovationLog(
        sensor=sensor,
        t_ns=keyframes_ns[index.keyframe],
        innovation=residual,
        sigma=sigma,
        nis=nis,
        status=status,
        nis_dof=dim,
    )
