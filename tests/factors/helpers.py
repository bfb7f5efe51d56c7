"""Shared pieces of the factor tests: random states and the NEES consistency check."""

from __future__ import annotations

import gtsam
import numpy as np
from numpy.typing import NDArray
from scipy.stats import chi2

from factors.axis_integration import ThrustSegments
from factors.axis_parameters import AxisParameters

FloatArray = NDArray[np.float64]


def random_rotation(rng: np.random.Generator, scale: float = 1.0) -> gtsam.Rot3:
    """A rotation ``Exp(scale * n)`` with ``n`` standard normal."""
    return gtsam.Rot3.Expmap(scale * rng.normal(size=3))


def random_pose(rng: np.random.Generator) -> gtsam.Pose3:
    """A pose with any orientation and a position within a few metres of the origin."""
    return gtsam.Pose3(random_rotation(rng), 3.0 * rng.normal(size=3))


def perturbed_pose(pose: gtsam.Pose3, rng: np.random.Generator, sigmas: FloatArray) -> gtsam.Pose3:
    """``pose`` retracted by a tangent sample ``N(0, diag(sigmas^2))`` (rotation first)."""
    return pose.retract(sigmas * rng.normal(size=6))


def key_names(factor: gtsam.NonlinearFactor) -> list[str]:
    """The factor's keys as ``x0``-style strings."""
    keys = factor.keys()
    return [gtsam.DefaultKeyFormatter(key) for key in keys]


def mean_nees_band(count: int, dim: int, confidence: float = 0.99) -> tuple[float, float]:
    """Two-sided band for the mean of ``count`` NEES samples of dimension ``dim``.

    The sum of ``count`` independent chi-square(dim) variables is chi-square(count dim).
    """
    tail = (1.0 - confidence) / 2.0
    dof = count * dim
    return float(chi2.ppf(tail, dof)) / count, float(chi2.ppf(1.0 - tail, dof)) / count


def solve_and_nees(
    graph: gtsam.NonlinearFactorGraph,
    initial: gtsam.Values,
    truth: gtsam.Values,
    keys: list[int],
) -> float:
    """Optimise ``graph`` from ``initial`` and return the NEES of ``keys`` against ``truth``.

    The error is ``truth (-) estimate`` in the estimate's tangent space, the
    covariance the joint marginal from ``gtsam.Marginals`` at the estimate.
    """
    params = gtsam.LevenbergMarquardtParams()
    params.setRelativeErrorTol(1e-12)
    params.setAbsoluteErrorTol(1e-12)
    estimate = gtsam.LevenbergMarquardtOptimizer(graph, initial, params).optimize()
    marginals = gtsam.Marginals(graph, estimate)
    delta = estimate.localCoordinates(truth)
    error = np.concatenate([delta.at(key) for key in keys])
    joint = marginals.jointMarginalCovariance(keys)
    covariance = np.block([[joint.at(row, col) for col in keys] for row in keys])
    return float(error @ np.linalg.solve(covariance, error))


#: Mass and drag of the speed-prediction tests (kg, N s/m, N s^2/m^2).
AXIS_PARAMS = AxisParameters(mass=113.0, linear_drag=30.0, quadratic_drag=80.0)
#: Segments shorter and longer than the 50 ms RK4 step, and a thrust reversal.
THRUST_SEGMENTS = ThrustSegments(
    durations_s=np.array([0.013, 0.05, 0.12, 0.5, 0.002, 0.3, 0.0501]),
    force_n=np.array([150.0, -200.0, 300.0, -250.0, 0.0, 120.0, 60.0]),
)
