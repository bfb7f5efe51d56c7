"""Bounded nonlinear least squares for problems with few unknowns.

Levenberg-Marquardt on the normal equations, in the units of a scale per unknown; bounds
by projection with an active set. With tens of unknowns and thousands of residuals the
normal equations cost one small matrix product per step, where a trust region that
factors the whole Jacobian (SVD) costs much more on a busy machine.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

_MAX_ITERATIONS = 100
_RELATIVE_TOLERANCE = 1e-6
_STEP_TOLERANCE = 1e-6
_MIN_DAMPING = 1e-9
_MAX_DAMPING = 1e12


def levenberg_marquardt(
    cost: Callable[[FloatArray], FloatArray],
    jacobian: Callable[[FloatArray], FloatArray],
    x: FloatArray,
    *,
    bounds: tuple[FloatArray, FloatArray],
    scale: FloatArray,
) -> FloatArray:
    """Minimise ``|cost(x)|^2`` within ``[lower, upper]`` from ``x``; ``jacobian(x)`` is
    ``d cost / d x``. Steps are taken in the units of ``scale``; an unknown on a bound
    that the step would cross is held there for that step (and the step solved again
    without it). Stops when the cost falls by less than a millionth of itself."""
    lower, upper = bounds
    f = cost(x)
    value = float(f @ f)
    damping = 1e-3
    for _ in range(_MAX_ITERATIONS):
        J = jacobian(x) * scale
        gradient = J.T @ f
        H = J.T @ J
        at_bound = ((x <= lower) & (gradient > 0.0)) | ((x >= upper) & (gradient < 0.0))
        while True:
            step, candidate = _bounded_step(
                (H, gradient, damping), at_bound, x, bounds=bounds, scale=scale
            )
            f_new = cost(candidate)
            new_value = float(f_new @ f_new)
            if new_value <= value:
                break
            damping *= 4.0
            if damping > _MAX_DAMPING:
                return x
        converged = value - new_value <= _RELATIVE_TOLERANCE * value
        x, f, value = candidate, f_new, new_value
        damping = max(damping / 3.0, _MIN_DAMPING)
        if converged or float(np.max(np.abs(step))) < _STEP_TOLERANCE:
            return x
    return x


def _bounded_step(
    system: tuple[FloatArray, FloatArray, float],
    held: BoolArray,
    x: FloatArray,
    *,
    bounds: tuple[FloatArray, FloatArray],
    scale: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """The damped Gauss-Newton step (scaled units) of ``system`` = (``J^T J``, ``J^T f``,
    damping) with ``held`` unknowns fixed, holding also every unknown the step would carry
    across its bound; and the point it reaches."""
    H, gradient, damping = system
    lower, upper = bounds
    held = held.copy()
    diagonal = np.maximum(np.diag(H), 1e-12)
    while True:
        A = H + damping * np.diag(diagonal)
        A[held, :] = 0.0
        A[:, held] = 0.0
        A[held, held] = 1.0
        step: FloatArray = -np.asarray(
            np.linalg.solve(A, np.where(held, 0.0, gradient)), dtype=np.float64
        )
        target: FloatArray = x + step * scale
        crossing = ~held & ((target < lower) | (target > upper))
        if not np.any(crossing):
            reached: FloatArray = np.clip(target, lower, upper)
            return step, reached
        held |= crossing
        x = np.where(crossing, np.clip(target, lower, upper), x)
