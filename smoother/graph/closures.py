"""Terrain loop closures: the full pass again with relative position factors between passes.

A :class:`PositionClosure` says ``p_n(b) - p_n(a) = measured_n`` (m, NED) along the
rows of ``directions`` with ``covariance`` (m^2), for keyframes ``a < b``
(:func:`factors.relative_position.relative_position_factor`). :func:`resmooth` runs the
full Gauss-Newton pass (:mod:`smoother.graph.batch`) on the causal pass's graph plus
one factor per closure, from the previous solution; the closures replace any extra
factors of the previous full pass. The factors join keyframes far apart: eliminated in
time order, every closure open across keyframe ``k`` would add its earlier pose to the
frontier at ``k``, so the pass orders the variables by COLAMD (gtsam) instead.

The closures fix where two passes are relative to each other; the drift they reveal is
mostly the magnetometer's slowly varying heading error, which the causal graph cannot
express (each keyframe's magnetometer factor trusts its heading to a fraction of a
degree). With a :class:`HeadingErrorModel` the pass replaces those factors by yaw
factors that subtract an estimated heading error (knots in time, a random walk between
them; :func:`factors.heading.heading_factor`), so the closures can turn the heading
rather than bend the velocities.

:func:`closure_errors` gives each closure's whitened error norm at a solution (the
Gaussian part, sigmas), from which the caller judges which closures the robust kernel
accepted.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import gtsam
import numpy as np
from numpy.typing import NDArray

from factors.heading import HeadingErrorKnots, heading_factor
from factors.keys import (
    AHRS_HEADING_BIAS_KEY,
    DVL_BORESIGHT_KEY,
    DVL_SCALE_KEY,
    E,
    KeyframeKeys,
    VariableKind,
    variable_dimension,
    variable_kind,
)
from factors.noise import RobustKernel, RobustSpec
from factors.relative_position import relative_position_factor
from smoother.graph.builder import FactorKind
from smoother.graph.options import MagFactor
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


@dataclass(frozen=True)
class HeadingErrorModel:
    """The magnetometer's slowly varying heading error, estimated with the closures: knots
    every ``knot_s`` seconds from the first keyframe, linear in between, a random walk of
    ``walk_rad_per_sqrt_s`` (rad/sqrt(s)) from knot to knot and ``first_sigma_rad`` about
    zero at the first."""

    knot_s: float
    walk_rad_per_sqrt_s: float
    first_sigma_rad: float


def _heading_error_factors(
    state: SmootherState, model: HeadingErrorModel
) -> tuple[gtsam.NonlinearFactorGraph, frozenset[int], list[int]]:
    """The magnetometer factors again with the heading error, its random walk and prior;
    the indices of the causal graph's magnetometer factors they replace; the knot keys."""
    index = state.forward.index.get(FactorKind.MAG)
    graph = gtsam.NonlinearFactorGraph()
    if index is None or index.keyframe.size == 0:
        return graph, frozenset(), []
    builder, t_ns = state.prepared.builder, keyframe_times(state)
    t_s = (t_ns - t_ns[0]).astype(np.float64) * 1e-9
    knots = max(2, math.ceil(t_s[-1] / model.knot_s) + 1)
    keys = [E(j) for j in range(knots)]
    field = np.asarray(builder.field_n, dtype=float)
    to_yaw = (
        1.0
        if state.options.mag_factor is MagFactor.YAW
        else float(np.linalg.norm(field) / math.hypot(field[0], field[1]))
    )
    for k in index.keyframe:
        u = t_s[k] / model.knot_s
        j = min(int(u), knots - 2)
        graph.add(
            heading_factor(
                KeyframeKeys.at(int(k)).pose,
                builder.mag_field_b[k],
                R_b_mag=np.eye(3),
                declination=builder.declination,
                sigma=float(builder.mag_sigma[k]) * to_yaw,
                robust=state.options.heading_robust,
                heading_error=HeadingErrorKnots(keys[j], keys[j + 1], min(u - j, 1.0)),
            )
        )
    graph.add(
        gtsam.PriorFactorVector(
            keys[0], np.zeros(1), gtsam.noiseModel.Isotropic.Sigma(1, model.first_sigma_rad)
        )
    )
    step = gtsam.noiseModel.Isotropic.Sigma(1, model.walk_rad_per_sqrt_s * math.sqrt(model.knot_s))
    for earlier, later in itertools.pairwise(keys):
        graph.add(gtsam.BetweenFactorVector(earlier, later, np.zeros(1), step))
    return graph, frozenset(int(i) for i in index.graph_index), keys


#: The mission-wide calibrations :func:`resmooth` can hold: the DVL's scale factor scales
#: the whole survey about its start, the yaw of its boresight and an AHRS's heading bias
#: turn it; the closures see neither (every crossing stays a crossing).
CALIBRATION_KEYS: tuple[int, ...] = (DVL_SCALE_KEY, DVL_BORESIGHT_KEY, AHRS_HEADING_BIAS_KEY)

#: The sigma of a held variable's prior, per tangent direction (its units: 1, rad, rad).
_HELD_SIGMA = 1.0e-6


def held_factors(values: gtsam.Values, keys: Sequence[int]) -> gtsam.NonlinearFactorGraph:
    """Priors holding the variables ``keys`` present in ``values`` at their values there
    (sigma ``_HELD_SIGMA`` per tangent direction); a Vector or Rot3 variable each."""
    graph = gtsam.NonlinearFactorGraph()
    for key in keys:
        if not values.exists(key):
            continue
        noise = gtsam.noiseModel.Isotropic.Sigma(variable_dimension(key), _HELD_SIGMA)
        kind = variable_kind(key)
        if kind is VariableKind.ROTATION:
            graph.add(gtsam.PriorFactorRot3(key, values.atRot3(key), noise))
        elif kind is VariableKind.VECTOR:
            graph.add(gtsam.PriorFactorVector(key, values.atVector(key), noise))
        else:
            raise ValueError(f"cannot hold {gtsam.DefaultKeyFormatter(key)} ({kind.value})")
    return graph


def resmooth(
    state: SmootherState,
    closures: Sequence[PositionClosure],
    kernel: str,
    parameter: float,
    *,
    heading_error: HeadingErrorModel | None = None,
    held: Sequence[int] = (),
    progress: Progress | None = None,
) -> SmootherState:
    """The full pass with ``closures`` (module docstring), from ``state``'s solution; their
    robust ``kernel`` (``none``, ``huber``, ``cauchy``, ``tukey``: :mod:`factors.noise`)
    with ``parameter`` (sigmas). With ``heading_error`` the magnetometer factors estimate
    the magnetometer's heading error too (:class:`HeadingErrorModel`). The variables
    ``held`` (e.g. :data:`CALIBRATION_KEYS`) stay at ``state``'s values
    (:func:`held_factors`). No marginals: the
    state's are None (with closures joining keyframes far apart, the two-filter marginals'
    frontier grows with every open closure)."""
    robust = RobustSpec(RobustKernel(kernel), parameter)
    start = state.batch.values
    extra = held_factors(start, held)
    without: frozenset[int] = frozenset()
    if heading_error is not None:
        heading, without, keys = _heading_error_factors(state, heading_error)
        extra.push_back(heading)
        missing = [key for key in keys if not start.exists(key)]
        if missing:
            start = gtsam.Values(start)
            for key in missing:
                start.insert(key, np.zeros(1))
    for closure in closures:
        extra.add(closure.factor(robust))
    return full_pass(
        state,
        extra,
        start=start,
        without=without,
        colamd=True,
        marginals=False,
        progress=progress,
    )


def heading_errors(state: SmootherState) -> FloatArray:
    """The estimated heading error at the knots (rad), empty without the model."""
    values = state.batch.values
    out = []
    j = 0
    while values.exists(E(j)):
        out.append(float(values.atVector(E(j))[0]))
        j += 1
    return np.asarray(out, dtype=np.float64)


def closure_errors(state: SmootherState, closures: Sequence[PositionClosure]) -> FloatArray:
    """Each closure's whitened error norm (sigmas, Gaussian part) at ``state``'s solution."""
    values = state.batch.values
    norms = [
        float(np.linalg.norm(closure.factor(None).whitenedError(values))) for closure in closures
    ]
    return np.asarray(norms, dtype=np.float64)
