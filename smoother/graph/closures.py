"""Terrain loop closures: the full pass again with relative position factors between passes.

A :class:`PositionClosure` says ``p_n(b) - p_n(a) = measured_n`` (m, NED) along the
rows of ``directions`` with ``covariance`` (m^2), for keyframes ``a < b``
(:func:`factors.relative_position.relative_position_factor`). :func:`resmooth` runs the
full Gauss-Newton pass (:mod:`smoother.graph.batch`) on the causal pass's graph plus
one factor per closure, from the previous solution; the closures replace any extra
factors of the previous full pass. The factors join keyframes far apart: eliminated in
time order, every closure open across keyframe ``k`` would add its earlier pose to the
frontier at ``k``, so the pass orders the variables by COLAMD (gtsam) instead.

:func:`closure_errors` gives each closure's whitened error norm at a solution (the
Gaussian part, sigmas), from which the caller judges which closures the robust kernel
accepted.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import gtsam
import numpy as np
from numpy.typing import NDArray

from factors.keys import KeyframeKeys
from factors.noise import RobustKernel, RobustSpec
from factors.relative_position import relative_position_factor
from smoother.graph.run import SmootherState, full_pass
from smoother.progress import Progress

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]


@dataclass(frozen=True)
class PositionClosure:
    """``p_n(keyframe_b) - p_n(keyframe_a) = measured_n`` (m, NED) along the rows of
    ``directions`` (m x 3, unit rows), with ``covariance`` (m x m, m^2)."""

    keyframe_a: int
    keyframe_b: int
    measured_n: FloatArray
    directions: FloatArray
    covariance: FloatArray

    def factor(self, robust: RobustSpec | None) -> gtsam.CustomFactor:
        """The closure's factor with kernel ``robust``."""
        return relative_position_factor(
            KeyframeKeys.at(self.keyframe_a).pose,
            KeyframeKeys.at(self.keyframe_b).pose,
            self.measured_n,
            directions=self.directions,
            covariance=self.covariance,
            robust=robust,
        )


def keyframe_times(state: SmootherState) -> Int64Array:
    """The keyframes' instants (int64 ns)."""
    t_ns: Int64Array = state.prepared.schedule.t_ns
    return t_ns


def keyframe_positions(state: SmootherState) -> FloatArray:
    """The full pass's keyframe positions ``p_n`` (K, 3), m."""
    values = state.batch.values
    return np.array(
        [
            values.atPose3(KeyframeKeys.at(k).pose).translation()
            for k in range(len(keyframe_times(state)))
        ]
    )


def resmooth(
    state: SmootherState,
    closures: Sequence[PositionClosure],
    kernel: str,
    parameter: float,
    *,
    marginals: bool = True,
    progress: Progress | None = None,
) -> SmootherState:
    """The full pass with ``closures`` (module docstring), from ``state``'s solution; their
    robust ``kernel`` (``none``, ``huber``, ``cauchy``, ``tukey``: :mod:`factors.noise`)
    with ``parameter`` (sigmas)."""
    robust = RobustSpec(RobustKernel(kernel), parameter)
    extra = gtsam.NonlinearFactorGraph()
    for closure in closures:
        extra.add(closure.factor(robust))
    graph = gtsam.NonlinearFactorGraph()
    graph.push_back(state.forward.graph)
    graph.push_back(extra)
    return full_pass(
        state,
        extra,
        start=state.batch.values,
        ordering=gtsam.Ordering.ColamdNonlinearFactorGraph(graph),
        marginals=marginals,
        progress=progress,
    )


def closure_errors(state: SmootherState, closures: Sequence[PositionClosure]) -> FloatArray:
    """Each closure's whitened error norm (sigmas, Gaussian part) at ``state``'s solution."""
    values = state.batch.values
    norms = [
        float(np.linalg.norm(closure.factor(None).whitenedError(values))) for closure in closures
    ]
    return np.asarray(norms, dtype=np.float64)
