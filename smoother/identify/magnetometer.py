"""Hard and soft iron of a magnetometer from a recording that turns it (paper eq. 34).

The magnetometer reads ``m = A m_s + b`` (T, sensor frame): ``m_s = R_mag_b R_bn m_n`` the
local field, of known magnitude ``F = |m_n|``, ``A`` the soft iron and ``b`` the hard iron.
The calibration finds ``W = A^-1`` (symmetric: the rotation part of ``A`` is a
misalignment, which the norm cannot see) and ``b`` with

    min sum_i (|W (m_i - b)| - F)^2                    (an ellipsoid fit constrained to F)

by Levenberg-Marquardt from an algebraic sphere fit, with the covariance
``s^2 (J^T J)^-1`` (``s`` the RMS residual). What the recording determines decides the
model (each entry's 1-sigma against ``HARD_SIGMA_FRACTION`` of ``F`` and ``SOFT_SIGMA``):

- ``hard and soft iron``: the nine unknowns (attitudes all round the sphere);
- ``hard iron only``: ``b`` with the soft iron as configured (too little of the sphere for
  the six soft-iron unknowns);
- ``horizontal components``: a recording that turns about one axis only (an ROV yawing
  level) leaves the samples near one plane (their thinnest spread below
  ``PLANAR_FRACTION`` of ``F``): a sphere of radius ``F`` through their circle would rest
  on the soft iron being right, so only the horizontal part is fitted: ``b_x, b_y`` and the
  horizontal 2x2 block of ``W`` in body axes, to the horizontal field ``sqrt(F_N^2 +
  F_E^2)`` (for a recording that stays level; the soft iron's coupling of the vertical
  field then shows as part of ``b_x, b_y``, which is what level headings need); the
  vertical ones stay as configured.

A recording that determines none of these is an :class:`~smoother.errors.EstimationError`
saying why (too little turn, or too noisy a field).

The coverage is the share of ``COVERAGE_CELLS`` directions spread evenly over the sphere
that lie within ``COVERAGE_RADIUS_DEG`` of a calibrated sample's direction. The field-norm
spread is ``std(|c|) / mean(|c|)`` of the calibrated field ``c = A^-1 (m - b)``, with the
configured calibration (before) and the new one (after); for the horizontal fit, of the
horizontal norm ``|c_b,xy|`` in body axes (what that fit makes constant).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import MagSpec
from smoother.errors import EstimationError
from smoother.identify.least_squares import levenberg_marquardt

FloatArray = NDArray[np.float64]

HARD_SIGMA_FRACTION = 0.002
PLANAR_FRACTION = 0.1
SOFT_SIGMA = 0.003
COVERAGE_CELLS = 400
COVERAGE_RADIUS_DEG = 20.0
_MAX_SAMPLES = 5000  # for the coverage's direction comparisons
_UNBOUNDED = np.inf


class IronModel(StrEnum):
    """What a recording determined."""

    FULL = "hard and soft iron"
    HARD = "hard iron only"
    HORIZONTAL = "horizontal components"


@dataclass(frozen=True)
class IronCalibration:
    """The calibrated iron and what the recording showed.

    ``hard_iron`` (3,) T and ``soft_iron`` (3, 3) as the configuration takes them
    (``m = A m_s + b``), ``hard_iron_sigma`` (3,) T and ``soft_iron_sigma`` (3, 3) their
    1-sigma (0 where held as configured); ``coverage`` (share of the sphere), the norm
    ``spread_before`` and ``spread_after`` (of the horizontal norm for the horizontal
    model), ``mean_norm_after`` and the ``expected_norm`` it aims at (T), the sample count.
    """

    model: IronModel
    hard_iron: FloatArray
    soft_iron: FloatArray
    hard_iron_sigma: FloatArray
    soft_iron_sigma: FloatArray
    coverage: float
    spread_before: float
    spread_after: float
    mean_norm_after: float
    expected_norm: float
    samples: int

    @property
    def norm_name(self) -> str:
        """What the spreads are of."""
        return "horizontal field norm" if self.model is IronModel.HORIZONTAL else "field norm"

    def message(self) -> str:
        """One line: what was fitted, the coverage, and how to get more when it is partial."""
        cover = f"coverage {100.0 * self.coverage:.0f} % of the sphere"
        if self.model is IronModel.FULL:
            return f"magnetometer: hard and soft iron fitted ({cover})"
        if self.model is IronModel.HARD:
            return (
                f"magnetometer: {cover} is too little for the soft iron: fitted the hard iron "
                "only, the soft iron stays as configured; record more attitudes for the full fit"
            )
        return (
            f"magnetometer: the recording turns about one axis only ({cover}): fitted the "
            "horizontal hard and soft iron (x, y) only, the vertical components stay as "
            "configured; record a calibration through all attitudes for the full fit"
        )

    def spec(self, configured: MagSpec) -> MagSpec:
        """``configured`` with this calibration's iron."""
        return replace(configured, hard_iron=self.hard_iron, soft_iron=self.soft_iron)


def calibrate_iron(m_mag: FloatArray, spec: MagSpec) -> IronCalibration:
    """Calibrate the iron of the samples ``m_mag`` (N, 3), T, sensor frame (module doc).

    An :class:`~smoother.errors.EstimationError` when not even the horizontal part is
    determined (a recording that hardly turns).
    """
    m = np.asarray(m_mag, dtype=float)
    if m.shape[0] < 20:
        raise EstimationError(f"magnetometer: {m.shape[0]} samples are too few to calibrate")
    field = float(np.linalg.norm(spec.field_n))
    centre = _sphere_centre(m)
    model, hard, soft, hard_sigma, soft_sigma = _determined(m, spec, field, centre)
    before = _calibrated(m, spec.hard_iron, _inverse(spec.soft_iron))
    after = _calibrated(m, hard, _inverse(soft))
    expected = field
    if model is IronModel.HORIZONTAL:  # the norms in the body's horizontal plane
        R_b_mag = spec.mounting.R_b_s
        before, after = (before @ R_b_mag.T)[:, :2], (after @ R_b_mag.T)[:, :2]
        expected = float(np.hypot(spec.field_n[0], spec.field_n[1]))
    return IronCalibration(
        model=model,
        hard_iron=hard,
        soft_iron=soft,
        hard_iron_sigma=hard_sigma,
        soft_iron_sigma=soft_sigma,
        coverage=sphere_coverage(_calibrated(m, hard, _inverse(soft))),
        spread_before=_spread(before),
        spread_after=_spread(after),
        mean_norm_after=float(np.mean(np.linalg.norm(after, axis=1))),
        expected_norm=expected,
        samples=int(m.shape[0]),
    )


def sphere_coverage(vectors: FloatArray) -> float:
    """Share of :data:`COVERAGE_CELLS` even directions within :data:`COVERAGE_RADIUS_DEG` of
    one of the ``vectors``' (N, 3) directions."""
    v = vectors[:: max(1, vectors.shape[0] // _MAX_SAMPLES)]
    directions = v / np.linalg.norm(v, axis=1, keepdims=True)
    cells = _fibonacci_sphere(COVERAGE_CELLS)
    near = math.cos(math.radians(COVERAGE_RADIUS_DEG))
    return float(np.mean(np.max(cells @ directions.T, axis=1) >= near))


def _determined(
    m: FloatArray, spec: MagSpec, field: float, centre: FloatArray
) -> tuple[IronModel, FloatArray, FloatArray, FloatArray, FloatArray]:
    """The richest model the samples determine, with its iron and sigmas."""
    hard_limit = HARD_SIGMA_FRACTION * field
    thinnest = float(np.sqrt(max(np.linalg.eigvalsh(np.cov(m.T))[0], 0.0)))
    if thinnest < PLANAR_FRACTION * field:
        return _horizontal(m, spec, hard_limit)
    b, W, sigma = _ellipsoid_fit(m, field, centre, field / _sphere_radius(m, centre) * np.eye(3))
    if np.max(sigma[:3]) < hard_limit and np.max(sigma[3:]) < SOFT_SIGMA:
        A = _inverse(W)
        return IronModel.FULL, b, A, sigma[:3], _symmetric(sigma[3:])
    W_configured = _inverse(spec.soft_iron)
    b, sigma_b = _hard_iron_fit(m, field, centre, W_configured)
    if np.max(sigma_b) < hard_limit:
        return IronModel.HARD, b, np.array(spec.soft_iron), sigma_b, np.zeros((3, 3))
    coverage = 100.0 * sphere_coverage(m - centre)
    raise EstimationError(
        f"magnetometer: the recording determines not even the hard iron (1-sigma "
        f"{1e9 * float(np.max(sigma_b)):.0f} nT, coverage {coverage:.0f} % of the sphere): "
        "record a steadier field through more attitudes"
    )


def _horizontal(
    m: FloatArray, spec: MagSpec, hard_limit: float
) -> tuple[IronModel, FloatArray, FloatArray, FloatArray, FloatArray]:
    """The x, y part in body axes (module docstring), mapped back to the sensor frame."""
    R_b_mag = spec.mounting.R_b_s
    m_b = m @ R_b_mag.T  # body axes: m_b = (R A R^T) m_s,b + R b
    field_h = float(np.hypot(spec.field_n[0], spec.field_n[1]))
    xy = m_b[:, :2]
    centre = _circle_centre(xy)
    radius = float(np.mean(np.linalg.norm(xy - centre, axis=1)))
    b2, W2, sigma = _ellipsoid_fit(xy, field_h, centre, field_h / radius * np.eye(2))
    if np.max(sigma[:2]) >= hard_limit or np.max(sigma[2:]) >= SOFT_SIGMA:
        coverage = 100.0 * sphere_coverage(m - _sphere_centre(m))
        raise EstimationError(
            "magnetometer: the recording does not turn the magnetometer enough to calibrate "
            f"even its horizontal iron (coverage {coverage:.0f} % of the sphere): turn it "
            "through at least a full circle"
        )
    A_b = R_b_mag @ spec.soft_iron @ R_b_mag.T
    A_b[:2, :2] = _inverse(W2)
    b_b = R_b_mag @ spec.hard_iron
    b_b[:2] = b2
    soft_sigma_b = np.zeros((3, 3))
    soft_sigma_b[:2, :2] = np.array([[sigma[2], sigma[4]], [sigma[4], sigma[3]]])  # W00 W11 W01
    hard_sigma_b = np.array([sigma[0], sigma[1], 0.0])
    R = R_b_mag.T
    return (
        IronModel.HORIZONTAL,
        R @ b_b,
        R @ A_b @ R.T,
        np.abs(R) @ hard_sigma_b,
        np.abs(R) @ soft_sigma_b @ np.abs(R).T,
    )


def _ellipsoid_fit(
    m: FloatArray, radius: float, b0: FloatArray, W0: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``b`` and symmetric ``W`` of ``min sum (|W (m_i - b)| - radius)^2`` in the dimension
    of ``m`` (3, or 2 for the horizontal fit), and the 1-sigma of ``[b, W_ij]`` (the ``W``
    entries in the order of :func:`_pairs`)."""
    dimension = m.shape[1]
    pairs = _pairs(dimension)

    def unpack(x: FloatArray) -> tuple[FloatArray, FloatArray]:
        W = np.empty((dimension, dimension))
        for value, (i, j) in zip(x[dimension:].tolist(), pairs, strict=True):
            W[i, j] = W[j, i] = value
        return x[:dimension], W

    def cost(x: FloatArray) -> FloatArray:
        b, W = unpack(x)
        result: FloatArray = np.linalg.norm((m - b) @ W.T, axis=1) - radius
        return result

    def jacobian(x: FloatArray) -> FloatArray:
        b, W = unpack(x)
        d = m - b
        c = d @ W.T
        n = c / np.linalg.norm(c, axis=1, keepdims=True)
        J = np.empty((m.shape[0], dimension + len(pairs)))
        J[:, :dimension] = -(n @ W)
        for k, (i, j) in enumerate(pairs):
            J[:, dimension + k] = n[:, i] * d[:, j] + (n[:, j] * d[:, i] if i != j else 0.0)
        return J

    x0 = np.concatenate([b0, [W0[i, j] for i, j in pairs]])
    scale = np.concatenate([np.full(dimension, radius), np.full(len(pairs), 0.1)])
    x = _solve(cost, jacobian, x0, scale)
    b, W = unpack(x)
    return b, W, _sigma(cost(x), jacobian(x))


def _pairs(dimension: int) -> list[tuple[int, int]]:
    """The entries of a symmetric matrix: the diagonal, then the upper triangle by rows."""
    diagonal = [(i, i) for i in range(dimension)]
    return diagonal + [(i, j) for i in range(dimension) for j in range(i + 1, dimension)]


def _hard_iron_fit(
    m: FloatArray, field: float, b0: FloatArray, W: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """``b`` with ``W`` held, and its 1-sigma."""

    def cost(b: FloatArray) -> FloatArray:
        result: FloatArray = np.linalg.norm((m - b) @ W.T, axis=1) - field
        return result

    def jacobian(b: FloatArray) -> FloatArray:
        c = (m - b) @ W.T
        n = c / np.linalg.norm(c, axis=1, keepdims=True)
        result: FloatArray = -(n @ W)
        return result

    b = _solve(cost, jacobian, b0, np.full(3, field))
    return b, _sigma(cost(b), jacobian(b))


def _solve(
    cost: Callable[[FloatArray], FloatArray],
    jacobian: Callable[[FloatArray], FloatArray],
    x0: FloatArray,
    scale: FloatArray,
) -> FloatArray:
    unbounded = np.full(x0.shape[0], _UNBOUNDED)
    return levenberg_marquardt(cost, jacobian, x0, bounds=(-unbounded, unbounded), scale=scale)


def _sigma(residual: FloatArray, J: FloatArray) -> FloatArray:
    """1-sigma of the unknowns: ``s^2 (J^T J)^-1`` with ``s`` the RMS residual (infinite
    along directions the data do not see)."""
    s2 = float(np.mean(residual**2)) * residual.shape[0] / max(1, residual.shape[0] - J.shape[1])
    scale = np.maximum(np.linalg.norm(J, axis=0), 1e-300)
    H = (J / scale).T @ (J / scale)
    eigenvalues = np.linalg.eigvalsh(H)
    if eigenvalues[0] <= 1e-12 * eigenvalues[-1]:
        return np.full(J.shape[1], np.inf)
    result: FloatArray = np.sqrt(s2 * np.diag(np.linalg.inv(H))) / scale
    return result


def _sphere_centre(m: FloatArray) -> FloatArray:
    """Algebraic sphere fit ``|m|^2 = 2 m . b + k`` (falls back to the mean)."""
    design = np.column_stack([2.0 * m, np.ones(m.shape[0])])
    solution, *_ = np.linalg.lstsq(design, np.sum(m**2, axis=1), rcond=None)
    centre: FloatArray = solution[:3]
    if not np.all(np.isfinite(centre)):
        centre = np.mean(m, axis=0)
    return centre


def _circle_centre(xy: FloatArray) -> FloatArray:
    """Algebraic circle fit ``|p|^2 = 2 p . c + k``."""
    design = np.column_stack([2.0 * xy, np.ones(xy.shape[0])])
    solution, *_ = np.linalg.lstsq(design, np.sum(xy**2, axis=1), rcond=None)
    result: FloatArray = solution[:2]
    return result


def _sphere_radius(m: FloatArray, centre: FloatArray) -> float:
    return float(np.mean(np.linalg.norm(m - centre, axis=1)))


def _inverse(matrix: FloatArray) -> FloatArray:
    result: FloatArray = np.linalg.inv(np.asarray(matrix, dtype=np.float64))
    return result


def _calibrated(m: FloatArray, hard: FloatArray, W: FloatArray) -> FloatArray:
    result: FloatArray = (m - hard) @ W.T
    return result


def _spread(c: FloatArray) -> float:
    norms = np.linalg.norm(c, axis=1)
    return float(np.std(norms) / np.mean(norms))


def _symmetric(values: FloatArray) -> FloatArray:
    """The 3x3 symmetric matrix of its entries in the order of :func:`_pairs`."""
    out = np.empty((3, 3))
    for value, (i, j) in zip(values.tolist(), _pairs(3), strict=True):
        out[i, j] = out[j, i] = value
    return out


def _fibonacci_sphere(n: int) -> FloatArray:
    """``n`` nearly even unit vectors (the Fibonacci lattice)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    azimuth = math.pi * (1.0 + math.sqrt(5.0)) * k
    r = np.sqrt(1.0 - z**2)
    return np.column_stack([r * np.cos(azimuth), r * np.sin(azimuth), z])
