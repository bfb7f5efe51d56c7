"""The horizontal offset between two passes' seabed patches, and how well the terrain fixes it.

Pass A's points ``a`` and pass B's points ``b`` (NED, m) see the same seabed; B's
navigation error differs from A's by an unknown horizontal offset ``o`` (m, north and
east) and a depth offset ``h``: B's points lie on A's seabed once moved by ``-o`` and
``-h``. The offset is found in two steps:

1. A coarse search: both patches gridded into ``coarse_cell_m`` cells (each pass's cells
   widened by one cell, so that crossing beam lines overlap), the mean-free squared depth
   difference over the common cells for every whole-cell shift within ``search_m``; the
   smallest wins.
2. Gauss-Newton on the common ``cell_m`` cells: in cell ``k`` pass A's mean point
   ``(x_a, z_a)`` and pass B's ``(x_b, z_b)`` give the residual

       r_k = (z_b - h) - z_a - g_k . (x_b - o - x_a)

   with ``g_k`` the seabed's gradient there (a plane fitted to both passes' points within
   ``fit_radius_m``: one pass's beam line fixes the slope along it, the crossing line the
   other). Huber weights (2 sigma) keep boulders and outliers from pulling.

The cell means quantise each pass's points, and what that leaves in the offset depends on
where the cell edges fall: with ``grid_phases`` 2 or 4 the registration is made again
with the points shifted by half a cell (north; east; both) and the offset is the mean of
the phases that agree with the first (the same status, within ``2 max_sigma_m``); the
uncertainty and status are the first phase's. A first phase that leaves the offset not
determined is the result (its offset is not used).

Uncertainty: with ``h`` profiled out, the information on ``o`` is
``I = sum_k (g_k - g_mean)(g_k - g_mean)^T / sigma^2`` (``sigma`` the residuals' RMS), so
the offset is fixed only where the slopes vary across the patch: on a flat or uniformly
sloping seabed ``I`` is singular. The gradients' own estimation noise (from each plane
fit) is subtracted from the scatter before inverting, so noise does not pass for relief.
A direction whose 1-sigma exceeds ``max_sigma_m`` is not determined: the status is
``determined`` (both directions), ``partly determined`` (one; e.g. sand waves with
straight crests fix the offset across them only) or ``not determined``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from smoother.mapping.grid import GridSpec

FloatArray = NDArray[np.float64]

DETERMINED = "determined"
PARTLY_DETERMINED = "partly determined"
NOT_DETERMINED = "not determined"


@dataclass(frozen=True)
class RegistrationOptions:
    """Cell sizes (m), the plane-fit radius (m), the largest 1-sigma of a determined
    direction (m), the fewest common cells, the Gauss-Newton iterations, the coarse
    candidates refined, the RMS ratio under which a distant second solution makes
    the offset ambiguous, the largest residual RMS of a registration (m; a worse fit
    found no common seabed: twice the configured beam range noise is the map's choice),
    and the grid phases averaged (1, 2 or 4; module docstring)."""

    coarse_cell_m: float = 0.5
    cell_m: float = 0.5
    fit_radius_m: float = 1.0
    max_sigma_m: float = 0.25
    min_cells: int = 5
    iterations: int = 15
    candidates: int = 8
    ambiguity_ratio: float = 3.0
    max_rms_m: float = 0.02
    grid_phases: int = 1

    def __post_init__(self) -> None:
        if self.grid_phases not in (1, 2, 4):
            raise ValueError(f"grid_phases must be 1, 2 or 4, got {self.grid_phases}")


@dataclass(frozen=True)
class Registration:
    """Pass B's seabed relative to pass A's.

    ``offset_n`` (2,): horizontal offset, m (north, east): where B puts a seabed feature
    minus where A puts it, i.e. B's horizontal navigation error minus A's. ``depth_offset_m``
    the same in depth. ``cov_n`` (2, 2) m^2 (NaN where undetermined), ``sigma_major_m`` and
    ``sigma_minor_m`` its principal 1-sigmas (inf where the terrain gives no information),
    ``major_direction_deg`` the direction of the worse one (clockwise from north),
    ``residual_rms_m`` the cell residuals' RMS after registration, ``cells`` the common
    cells used, ``status`` one of :data:`DETERMINED`, :data:`PARTLY_DETERMINED`,
    :data:`NOT_DETERMINED`.
    """

    offset_n: FloatArray
    depth_offset_m: float
    cov_n: FloatArray
    sigma_major_m: float
    sigma_minor_m: float
    major_direction_deg: float
    residual_rms_m: float
    cells: int
    status: str

    def to_json(self) -> dict[str, object]:
        """Plain values for summary.json."""
        return {
            "status": self.status,
            "offset_n_m": self.offset_n.tolist(),
            "depth_offset_m": self.depth_offset_m,
            "cov_n_m2": self.cov_n.tolist(),
            "sigma_major_m": self.sigma_major_m,
            "sigma_minor_m": self.sigma_minor_m,
            "major_direction_deg": self.major_direction_deg,
            "residual_rms_m": self.residual_rms_m,
            "cells": self.cells,
        }


def _widened(spec: GridSpec, p: FloatArray) -> FloatArray:
    """Mean depth per cell of ``spec``, empty cells next to data filled with their
    neighbours' mean (NaN elsewhere)."""
    rows, cols = spec.cell_of(p)
    inside = (rows >= 0) & (rows < spec.shape[0]) & (cols >= 0) & (cols < spec.shape[1])
    total = np.zeros(spec.shape)
    count = np.zeros(spec.shape)
    np.add.at(total, (rows[inside], cols[inside]), p[inside, 2])
    np.add.at(count, (rows[inside], cols[inside]), 1.0)
    pad_t, pad_c = np.pad(total, 1), np.pad(count, 1)
    h, w = spec.shape
    near_t = sum(
        pad_t[1 + i : 1 + i + h, 1 + j : 1 + j + w] for i in (-1, 0, 1) for j in (-1, 0, 1)
    )
    near_c = sum(
        pad_c[1 + i : 1 + i + h, 1 + j : 1 + j + w] for i in (-1, 0, 1) for j in (-1, 0, 1)
    )
    with np.errstate(invalid="ignore", divide="ignore"):
        own = np.where(count > 0, total / count, np.nan)
        near = np.where(near_c > 0, near_t / near_c, np.nan)
    result: FloatArray = np.where(count > 0, own, near)
    return result


def _coarse_candidates(
    a: FloatArray, b: FloatArray, search_m: float, cell: float, count: int
) -> list[FloatArray]:
    """The whole-cell shifts (m, north, east) that move B onto A best: the ``count`` lowest
    local minima of the mean-free squared depth difference over the common widened cells
    (step 1 of the module docstring)."""
    reach = math.ceil(search_m / cell)
    both = np.vstack([a, b])
    spec = GridSpec.covering(both, cell)
    spec = GridSpec(
        spec.north0 - reach * cell,
        spec.east0 - reach * cell,
        cell,
        (spec.shape[0] + 2 * reach, spec.shape[1] + 2 * reach),
    )
    grid_a, grid_b = _widened(spec, a), _widened(spec, b)
    h, w = spec.shape
    core_a = grid_a[reach : h - reach, reach : w - reach]
    side = 2 * reach + 1
    costs = np.full((side, side), np.inf)
    for si in range(-reach, reach + 1):
        # every east shift sj of this north shift at once: row k is sj = k - reach
        moved = np.stack(
            [
                grid_b[reach - si : h - reach - si, reach - sj : w - reach - sj]
                for sj in range(-reach, reach + 1)
            ]
        ).reshape(side, -1)
        costs[si + reach] = _shift_costs(core_a.reshape(-1) - moved)
    padded = np.pad(costs, 1, constant_values=np.inf)
    neighbours = np.stack(
        [
            padded[1 + i : 1 + i + side, 1 + j : 1 + j + side]
            for i in (-1, 0, 1)
            for j in (-1, 0, 1)
            if (i, j) != (0, 0)
        ]
    )
    minima = np.isfinite(costs) & (costs <= neighbours.min(axis=0))
    rows, cols = np.nonzero(minima)
    order = np.argsort(costs[rows, cols])[:count]
    return [np.array([(rows[k] - reach) * cell, (cols[k] - reach) * cell]) for k in order]


def _shift_costs(d: FloatArray) -> FloatArray:
    """Per row of depth differences ``d`` (S, C; NaN where a cell is empty in either pass)
    the coarse cost ``mean((d - median d)^2) (1 + 4 / n)`` over its ``n`` finite values;
    inf for rows with fewer than 12."""
    finite = np.isfinite(d)
    n = np.count_nonzero(finite, axis=1)
    ordered = np.sort(d, axis=1)  # NaN last: the finite values lead, in order
    rows = np.arange(d.shape[0])
    usable = n >= 12
    low = ordered[rows, np.maximum(n - 1, 0) // 2]
    high = ordered[rows, n // 2 * (n > 0)]
    median = np.where(usable, 0.5 * (low + high), 0.0)
    squares = np.where(finite, (d - median[:, None]) ** 2, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        cost = np.sum(squares, axis=1) / n * (1.0 + 4.0 / n)
    return np.where(usable, cost, np.inf)


@dataclass(frozen=True)
class _Cells:
    """Common cells of A and B (moved): mean points and the fitted gradients."""

    x_a: FloatArray
    z_a: FloatArray
    x_b: FloatArray
    z_b: FloatArray
    gradient: FloatArray
    gradient_cov: FloatArray

    @classmethod
    def empty(cls) -> _Cells:
        """No common cell."""
        return cls(*(np.zeros((0, 2)), np.zeros(0)) * 2, np.zeros((0, 2)), np.zeros((0, 2, 2)))


@dataclass(frozen=True)
class _Patches:
    """Both passes' points (NED, m) and k-d trees over their horizontal positions."""

    a: FloatArray
    b: FloatArray
    tree_a: cKDTree
    tree_b: cKDTree

    @classmethod
    def of(cls, a: FloatArray, b: FloatArray) -> _Patches:
        """The patches ``a`` and ``b`` with their trees."""
        return cls(a, b, cKDTree(a[:, :2]), cKDTree(b[:, :2]))


def _common_cells(patches: _Patches, move: FloatArray, options: RegistrationOptions) -> _Cells:
    """Cells of ``cell_m`` holding points of both A and B moved by ``move`` (north, east,
    depth; m), with per-cell means and the seabed gradient fitted to both passes' points
    around the cell."""
    a, b_moved = patches.a, patches.b + move
    both = np.vstack([a, b_moved])
    spec = GridSpec.covering(both, options.cell_m)
    size = spec.shape[0] * spec.shape[1]

    def means(p: FloatArray) -> tuple[FloatArray, FloatArray]:
        rows, cols = spec.cell_of(p)
        flat = rows * spec.shape[1] + cols
        count = np.bincount(flat, minlength=size)
        sums = np.stack([np.bincount(flat, p[:, k], minlength=size) for k in range(3)], axis=1)
        return np.asarray(count, dtype=float), np.asarray(sums, dtype=float)

    count_a, sum_a = means(a)
    count_b, sum_b = means(b_moved)
    common = np.flatnonzero((count_a > 0) & (count_b > 0))
    mean_a = sum_a[common] / count_a[common, None]
    mean_b = sum_b[common] / count_b[common, None]
    centres = 0.5 * (mean_a[:, :2] + mean_b[:, :2])
    gradient, gradient_cov = _plane_gradients(centres, patches, move, options.fit_radius_m)
    usable = np.isfinite(gradient[:, 0])
    return _Cells(
        x_a=mean_a[usable, :2],
        z_a=mean_a[usable, 2],
        x_b=mean_b[usable, :2],
        z_b=mean_b[usable, 2],
        gradient=gradient[usable],
        gradient_cov=gradient_cov[usable],
    )


#: Plane fits with fewer points, or a worse-conditioned ``X^T X``, give no gradient.
_MIN_FIT_POINTS = 6
_MAX_FIT_CONDITION = 1e8


def _plane_gradients(
    centres: FloatArray, patches: _Patches, move: FloatArray, radius_m: float
) -> tuple[FloatArray, FloatArray]:
    """Per centre (K, 2) the gradient (K, 2) of the plane ``z = c0 + g . (x - centre)`` fitted
    by least squares to the points of A and of B moved by ``move`` within ``radius_m``
    (the trees of the unmoved patches, queried at the centres moved back), and its
    covariance (K, 2, 2) ``s^2 [(X^T X)^-1]_g`` (``s^2`` the residual variance with 3
    parameters); NaN where fewer than :data:`_MIN_FIT_POINTS` points or ``X^T X`` worse
    conditioned than :data:`_MAX_FIT_CONDITION`. All fits at once: the normal equations
    summed per centre over its (centre, point) pairs."""
    k = centres.shape[0]
    gradient = np.full((k, 2), np.nan)
    gradient_cov = np.full((k, 2, 2), np.nan)
    if k == 0:
        return gradient, gradient_cov
    pairs_a = cKDTree(centres).sparse_distance_matrix(
        patches.tree_a, radius_m, output_type="ndarray"
    )
    pairs_b = cKDTree(centres - move[:2]).sparse_distance_matrix(
        patches.tree_b, radius_m, output_type="ndarray"
    )
    cell = np.concatenate([pairs_a["i"], pairs_b["i"]]).astype(np.int64)
    xyz = np.vstack([patches.a[pairs_a["j"]], patches.b[pairs_b["j"]] + move])
    X = np.column_stack([np.ones(cell.size), xyz[:, :2] - centres[cell]])
    z = xyz[:, 2]
    upper = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]
    sums = {(i, j): np.bincount(cell, X[:, i] * X[:, j], minlength=k) for i, j in upper}
    XtX = np.stack(
        [sums[min(i, j), max(i, j)] for i in range(3) for j in range(3)], axis=1
    ).reshape(k, 3, 3)
    Xtz = np.stack([np.bincount(cell, X[:, i] * z, minlength=k) for i in range(3)], axis=1)
    n = np.bincount(cell, minlength=k)
    eigenvalues = np.linalg.eigvalsh(XtX)
    with np.errstate(divide="ignore", invalid="ignore"):
        condition = eigenvalues[:, -1] / eigenvalues[:, 0]
    fit = (n >= _MIN_FIT_POINTS) & (eigenvalues[:, 0] > 0.0) & (condition <= _MAX_FIT_CONDITION)
    if not fit.any():
        return gradient, gradient_cov
    inverse = np.linalg.inv(XtX[fit])
    coef = np.full((k, 3), np.nan)
    coef[fit] = np.einsum("kij,kj->ki", inverse, Xtz[fit])
    residual = z - np.sum(X * coef[cell], axis=1)
    rss = np.bincount(cell, np.where(fit[cell], residual, 0.0) ** 2, minlength=k)
    variance = rss[fit] / np.maximum(n[fit] - 3, 1)
    gradient[fit] = coef[fit, 1:]
    gradient_cov[fit] = variance[:, None, None] * inverse[:, 1:, 1:]
    return gradient, gradient_cov


def _residuals(cells: _Cells, step: FloatArray) -> FloatArray:
    """``r_k`` of the module docstring for B's cells moved further by ``step`` (north, east,
    depth)."""
    dx = cells.x_b + step[:2] - cells.x_a
    result: FloatArray = (cells.z_b + step[2]) - cells.z_a - np.sum(cells.gradient * dx, axis=1)
    return result


def register_patches(
    a: FloatArray,
    b: FloatArray,
    *,
    search_m: float,
    options: RegistrationOptions | None = None,
) -> Registration:
    """Register pass B's points ``b`` (M, 3) on pass A's ``a`` (N, 3), NED m (module
    docstring); ``search_m`` bounds the horizontal offset looked for.

    Each coarse candidate is refined; the one with the smallest residual RMS wins. When
    another refined solution more than ``2 max_sigma_m`` away fits nearly as well
    (RMS within ``ambiguity_ratio``), the terrain does not tell them apart and the
    offset is not determined.
    """
    options = options or RegistrationOptions()
    first = _register(a, b, search_m, options)
    if options.grid_phases == 1 or first.status == NOT_DETERMINED:
        return first  # an undetermined offset is not used: no phase to average
    half = 0.5 * options.cell_m
    shifts = [np.array([n, e, 0.0]) for n, e in ((half, 0), (0, half), (half, half))]
    others = [
        _register(a + shift, b + shift, search_m, options)
        for shift in shifts[: options.grid_phases - 1]
    ]
    agreeing = [
        r.offset_n
        for r in others
        if r.status == first.status
        and float(np.linalg.norm(r.offset_n - first.offset_n)) <= 2.0 * options.max_sigma_m
    ]
    if not agreeing:
        return first
    return replace(first, offset_n=np.mean([first.offset_n, *agreeing], axis=0))


def _register(
    a: FloatArray, b: FloatArray, search_m: float, options: RegistrationOptions
) -> Registration:
    """One phase of :func:`register_patches`."""
    patches = _Patches.of(a, b)
    fits = [
        _refine(patches, np.array([shift[0], shift[1], 0.0]), options)
        for shift in _coarse_candidates(a, b, search_m, options.coarse_cell_m, options.candidates)
    ]
    fits = [f for f in fits if f.rms < math.inf]
    if not fits:
        return _result(_Cells.empty(), np.zeros(3), np.ones(0), options, ambiguous=False)
    fits.sort(key=lambda f: f.rms)
    best = fits[0]
    ambiguous = any(
        float(np.linalg.norm(f.move[:2] - best.move[:2])) > 2.0 * options.max_sigma_m
        and f.rms < options.ambiguity_ratio * best.rms
        for f in fits[1:]
    )
    return _result(best.cells, best.move, best.weights, options, ambiguous=ambiguous)


@dataclass(frozen=True)
class _Fit:
    """A refined solution: B's move (north, east, depth; m), its cells, weights, RMS (m)."""

    move: FloatArray
    cells: _Cells
    weights: FloatArray
    rms: float


def _refine(patches: _Patches, move: FloatArray, options: RegistrationOptions) -> _Fit:
    """Gauss-Newton from ``move`` (step 2 of the module docstring)."""
    cells = _common_cells(patches, move, options)
    if cells.z_a.size:
        move = move.copy()
        move[2] = -float(np.median(_residuals(cells, np.zeros(3))))
    weights = np.ones(0)
    for _ in range(options.iterations):
        cells = _common_cells(patches, move, options)
        if cells.z_a.size < options.min_cells:
            return _Fit(move, cells, np.ones(0), math.inf)
        residual = _residuals(cells, np.zeros(3))
        sigma = max(1.4826 * float(np.median(np.abs(residual - np.median(residual)))), 1e-3)
        weights = np.minimum(1.0, 2.0 * sigma / np.maximum(np.abs(residual), 1e-12))
        J = np.column_stack([-cells.gradient, np.ones(cells.z_a.size)])  # d r / d step
        JtW = J.T * weights
        normal = JtW @ J + np.diag([1e-3, 1e-3, 0.0]) * float(np.sum(weights))
        step = -np.linalg.solve(normal, JtW @ residual)
        step[:2] = np.clip(step[:2], -1.0, 1.0)
        move = move + step
        if float(np.linalg.norm(step[:2])) < 1e-3:
            break
    cells = _common_cells(patches, move, options)
    if cells.z_a.size < options.min_cells:
        return _Fit(move, cells, np.ones(0), math.inf)
    residual = _residuals(cells, np.zeros(3))
    sigma = max(1.4826 * float(np.median(np.abs(residual - np.median(residual)))), 1e-3)
    weights = np.minimum(1.0, 2.0 * sigma / np.maximum(np.abs(residual), 1e-12))
    rms = math.sqrt(float(np.sum(weights * residual**2)) / max(cells.z_a.size - 3, 1))
    return _Fit(move, cells, weights, rms)


def _result(
    cells: _Cells,
    move: FloatArray,
    weights: FloatArray,
    options: RegistrationOptions,
    *,
    ambiguous: bool,
) -> Registration:
    """The registration of B moved by ``move`` onto A, with its uncertainty."""
    n = cells.z_a.size
    offset = -move[:2]
    if n < options.min_cells or weights.size != n:
        return Registration(
            offset_n=offset,
            depth_offset_m=float(-move[2]),
            cov_n=np.full((2, 2), np.nan),
            sigma_major_m=math.inf,
            sigma_minor_m=math.inf,
            major_direction_deg=float("nan"),
            residual_rms_m=float("nan"),
            cells=n,
            status=NOT_DETERMINED,
        )
    residual = _residuals(cells, np.zeros(3))
    w = weights / np.mean(weights)
    sigma2 = float(np.sum(w * residual**2)) / max(n - 3, 1)
    g = cells.gradient
    g_mean = np.sum(w[:, None] * g, axis=0) / np.sum(w)
    centred = g - g_mean
    scatter = np.einsum("k,ki,kj->ij", w, centred, centred)
    noise = np.einsum("k,kij->ij", w, cells.gradient_cov)
    relief, axes = np.linalg.eigh(scatter - noise)
    variances = np.where(relief > 0.0, sigma2 / np.where(relief > 0.0, relief, 1.0), np.inf)
    sigmas = np.sqrt(variances)
    worse = int(np.argmax(sigmas))
    fits = not ambiguous and math.sqrt(sigma2) <= options.max_rms_m
    determined = int(np.count_nonzero(sigmas <= options.max_sigma_m)) if fits else 0
    cov = (
        axes @ np.diag(variances) @ axes.T
        if np.all(np.isfinite(variances))
        else np.full((2, 2), np.nan)
    )
    major = axes[:, worse]
    return Registration(
        offset_n=offset,
        depth_offset_m=float(-move[2]),
        cov_n=cov,
        sigma_major_m=float(sigmas[worse]),
        sigma_minor_m=float(sigmas[1 - worse]),
        major_direction_deg=float(np.degrees(np.arctan2(major[1], major[0])) % 180.0),
        residual_rms_m=float(math.sqrt(sigma2)),
        cells=n,
        status=(DETERMINED, PARTLY_DETERMINED, NOT_DETERMINED)[2 - determined],
    )
