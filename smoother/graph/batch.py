"""The full smoothing pass: Gauss-Newton over the whole graph, driven from Python.

Every factor of the mission sits in one ``NonlinearFactorGraph`` and the
estimate in a Python-held ``gtsam.Values``, so the Python ``CustomFactor``
callbacks get the ``Values`` without a copy (a C++-held one, as inside an
optimizer object, is copied whole into every callback). One iteration::

    J, r = graph.linearize(values)            # all factors at the estimate
    delta = argmin |J delta - r|^2            # multifrontal elimination
    values <- values.retract(delta)

Each step is accepted on the graph's error (robust losses included; one pass
of callbacks without Jacobians), halved while it raises the error (at most
six times) before the pass stops at a minimum. Iterations stop when the error decreases by less
than ``relative_tolerance`` of itself. The linearisation at the final estimate
is kept: :mod:`smoother.graph.marginals` recovers the covariances from it
without another pass of callbacks.

The elimination ordering is the time order of the keyframes (pose, velocity,
bias, current) with the mission-wide variables last: the graph is a chain
plus a few globals, so that order has no fill beyond the separators of
neighbouring keyframes and the globals, and elimination is linear in the
number of keyframes. Elimination is by Cholesky (three times faster), and by
QR (``gtsam.EliminateQR``) when gtsam's Cholesky declares the system
indeterminate: its pivot test rejects some well-posed systems of this kind
(the tight IMU bias random walk of a MEMS unit, whitened by ~1e6, next to
loose priors of ~1). Started from the fixed-lag estimate the
pass converges in a few iterations to the full batch optimum (tests compare
it with ``gtsam.LevenbergMarquardtOptimizer`` on the same graph).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import gtsam

from factors.keys import KeyframeKeys

#: Halve a step at most this many times before declaring a minimum.
_MAX_STEP_HALVINGS = 6


@dataclass(frozen=True)
class BatchResult:
    """Solution of the full pass and how it got there (errors are 0.5 sum of whitened^2).

    ``linear``: the graph linearised at ``values``.
    ``errors``: the error of each accepted estimate, the first one the start.
    """

    values: gtsam.Values
    linear: gtsam.GaussianFactorGraph
    iterations: int
    errors: list[float]
    converged: bool
    seconds: float

    @property
    def initial_error(self) -> float:
        """Error of the starting estimate."""
        return self.errors[0]

    @property
    def final_error(self) -> float:
        """Error of the solution."""
        return self.errors[-1]


def keyframe_ordering(keyframes: int, global_keys: list[int]) -> gtsam.Ordering:
    """Time-ordered elimination: ``X, V, B, C`` of keyframe 0, 1, ..., then the globals."""
    ordering = gtsam.Ordering()
    for k in range(keyframes):
        keys = KeyframeKeys.at(k)
        for key in (keys.pose, keys.velocity, keys.bias, keys.current):
            ordering.push_back(key)
    for key in global_keys:
        ordering.push_back(key)
    return ordering


def solve(linear: gtsam.GaussianFactorGraph, ordering: gtsam.Ordering) -> gtsam.VectorValues:
    """Least-squares step of a linearisation: Cholesky, QR if Cholesky refuses."""
    try:
        return linear.optimize(ordering)
    except RuntimeError:
        return linear.optimize(ordering, gtsam.EliminateQR)


def gauss_newton(
    graph: gtsam.NonlinearFactorGraph,
    values: gtsam.Values,
    ordering: gtsam.Ordering,
    *,
    max_iterations: int,
    relative_tolerance: float,
) -> BatchResult:
    """Gauss-Newton with step halving on a Python-held ``values`` (module docstring)."""
    clock = time.perf_counter()
    current = values
    error = graph.error(current)
    linear = graph.linearize(current)
    errors = [error]
    converged = False
    iterations = 0
    while iterations < max_iterations and not converged:
        iterations += 1
        delta = solve(linear, ordering)
        step = 1.0
        for _ in range(_MAX_STEP_HALVINGS + 1):
            candidate = current.retract(delta if step == 1.0 else delta.scale(step))
            candidate_error = graph.error(candidate)
            if candidate_error <= error:
                break
            step *= 0.5
        else:
            converged = True
            break
        converged = error - candidate_error <= relative_tolerance * candidate_error
        current, error = candidate, candidate_error
        linear = graph.linearize(current)
        errors.append(error)
    return BatchResult(
        values=current,
        linear=linear,
        iterations=iterations,
        errors=errors,
        converged=converged,
        seconds=time.perf_counter() - clock,
    )
