"""The DVL's tilt on its mounting from its beams where passes cross (the patch test).

A velocity along the direction of travel is the same vector after any rotation about it,
so the DVL's velocities cannot show a roll of the DVL about the body's x axis on a
mission flown along its lines. Its beams can: a DVL rolled by ``theta_x`` lowers the
seabed points on one side of its track and raises those on the other, by ``theta_x`` times
their distance from the track. Where two passes see the same seabed with different
headings (a crossing, or a line and its return) the two passes' points on the same spot
sit at different distances from their tracks, and the seabed itself is common.

A beam's seabed point (:mod:`smoother.mapping.points`: ``x_n = p_n + R_nb (t_b_dvl +
r R_b_dvl u)``) placed with ``Exp(phi) R_b_dvl`` instead (``phi = (phi_x, phi_y, 0)`` about
body x and y) moves in depth by ``s . phi``, ``s_j = [R_nb (e_j x r R_b_dvl u)]_down``.
Where the placement is right (``phi`` the true tilt ``theta``:
``R_b_dvl,true = Exp(theta) R_b_dvl``) both passes put the seabed at the same depth. Near
a crossing ``k``, on each :data:`CELL_M` cell that both passes' points share, the seabed is
a plane (any relief, at that scale), so each point ``i`` in cell ``c`` gives

    z_i = h_c + g_c . (x_i - x_c) + [B] (dz_k - g_c . delta_k) - s_i . theta

(``[B]`` for pass B's points only: ``dz_k`` the passes' depth offset, ``delta_k`` B's
horizontal shift beyond the registration's offset, which B's points are moved back by
where the terrain's relief fixes it, :func:`_offset`). The cells' planes are eliminated
(each cell's least squares on ``[1, dn, de]`` projected out), ``(dz_k, delta_k, theta)``
solved by least squares (a ridge :data:`SHIFT_RIDGE` on ``delta_k``; ``g_c`` from the cell's
plane), relinearised about the shift until it moves less than :data:`SHIFT_CONVERGED_M`,
points beyond :data:`OUTLIER_SIGMAS` robust sigmas left out. ``theta_k``'s covariance
``P_k`` is ``s_k^2`` times the inverse of its normal matrix with the other unknowns
eliminated, ``s_k^2`` from the residuals. A crossing whose headings leave ``theta``
undetermined (two passes the same way: the smallest eigenvalue of its information below
:data:`MIN_INFORMATION` of the largest), whose tilt exceeds :data:`MAX_TILT_RAD` (a failed
fit), or that disagrees with the others (:data:`CONSISTENT_CHI2`, :func:`_consistent`)
gives none. The tilt is the others' weighted mean with covariance ``(sum P_k^-1)^-1``,
scaled by the Birge ratio ``chi^2 / (2 (K - 1))`` of the crossings about it where that
exceeds one. At most :data:`MAX_CROSSINGS` crossings are fitted, spread over the mission.

The tilt is relative to gravity as the trajectory's attitude has it: a roll error of the
estimate turns every pass's points alike and is indistinguishable from a roll of the DVL.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smoother.estimate import Estimate
from smoother.mapping.crossovers import Crossing
from smoother.mapping.points import BeamGeometry, BeamMounting, SeabedPoints
from smoother.mapping.pose import poses_at
from smoother.mapping.registration import (
    DETERMINED,
    PARTLY_DETERMINED,
    Registration,
    RegistrationOptions,
)
from smoother.streams import DvlSamples

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

#: Fewest common cells of a crossing.
MIN_CELLS = 6
#: Points whose residual exceeds this many robust sigmas are left out.
OUTLIER_SIGMAS = 4.0
#: A crossing's information about the tilt, smallest over largest eigenvalue, below
#: which its headings do not determine both axes.
MIN_INFORMATION = 0.05
#: A crossing's tilt beyond this (rad) is a failed fit (its registration wrong, or a
#: rotation the DVL's velocities should have found first): it gives none.
MAX_TILT_RAD = math.radians(5.0)
#: A crossing whose tilt is further than this from the others' (chi-square, two angles;
#: 3 sigma) is left out, the worst first, while three or more remain.
CONSISTENT_CHI2 = 11.83
#: Crossings fitted at most (spread over the mission): two dozen determine the tilt to a
#: hundredth of a degree, and the fit's cost grows with them.
MAX_CROSSINGS = 24
#: The common cells' size, m.
CELL_M = 0.5
#: Ridge on a cell plane's slopes (m^2 of spread): where a cell's points lie on one line
#: the slope across it is left at zero.
RIDGE_M2 = 1e-4
#: Ridge on pass B's further shift, per point: (a point's depth noise / the shift's prior
#: spread)^2 with 0.01 m and 1 m (a seabed of uniform slope cannot tell a shift from a
#: depth offset).
SHIFT_RIDGE = (0.01 / 1.0) ** 2
#: Relinearisations of B's shift per crossing at most, and the step that ends them (m).
SHIFT_ITERATIONS = 10
SHIFT_CONVERGED_M = 0.005

DETERMINED_TILT = "determined"
NO_CROSSING = "no crossing of two headings"


@dataclass(frozen=True)
class BeamTilt:
    """The DVL's tilt about body x and y (rad), ``theta_b`` (2,), with covariance ``cov``
    (2, 2) rad^2, from ``crossings`` crossings and ``cells`` common cells; ``status``
    :data:`DETERMINED_TILT` or why not (then ``theta_b`` is zero, ``cov`` infinite)."""

    theta_b: FloatArray
    cov: FloatArray
    crossings: int
    cells: int
    birge_ratio: float
    status: str

    @property
    def sigma_b(self) -> FloatArray:
        """1-sigma about body x and y, rad."""
        return np.sqrt(np.diag(self.cov))

    def to_json(self) -> dict[str, object]:
        """Plain values for summary.json (degrees)."""
        determined = self.status == DETERMINED_TILT
        return {
            "status": self.status,
            "about_body_xy_deg": np.rad2deg(self.theta_b).tolist() if determined else None,
            "sigma_body_xy_deg": np.rad2deg(self.sigma_b).tolist() if determined else None,
            "crossings": self.crossings,
            "cells": self.cells,
            "birge_ratio": self.birge_ratio if determined else None,
        }


@dataclass(frozen=True)
class _Points:
    """Seabed points in time order: stamp (M,) ns, position (M, 3) m NED, depth
    sensitivity to the tilt (M, 2) m/rad."""

    t_ns: Int64Array
    p_n: FloatArray
    sensitivity: FloatArray


def tilt_points(
    estimate: Estimate,
    dvl: DvlSamples,
    geometry: BeamGeometry,
    mounting: BeamMounting,
    points: SeabedPoints,
) -> _Points:
    """The map's seabed ``points`` (placed with ``mounting``) with their depths'
    sensitivity to a further tilt about body x and y (module docstring)."""
    pings, row = np.unique(points.ping, return_inverse=True)
    R_nb = poses_at(estimate, dvl.t_ns[pings]).R_nb[row]  # the points lie inside
    r = dvl.beam_ranges[points.ping, points.beam]
    beam_b = r[:, None] * (geometry.unit_dvl[points.beam] @ mounting.R_b_dvl.T)
    # e_x x l = (0, -l_z, l_y), e_y x l = (l_z, 0, -l_x); the down row of R_nb times them
    down = R_nb[:, 2, :]
    s_x = -down[:, 1] * beam_b[:, 2] + down[:, 2] * beam_b[:, 1]
    s_y = down[:, 0] * beam_b[:, 2] - down[:, 2] * beam_b[:, 0]
    return _Points(points.t_ns, points.p_n, np.stack([s_x, s_y], axis=1))


@dataclass(frozen=True)
class _CrossingTilt:
    theta: FloatArray
    information: FloatArray
    cells: int


def _window(points: _Points, t_lo_ns: int, t_hi_ns: int) -> slice:
    first = int(np.searchsorted(points.t_ns, t_lo_ns, side="left"))
    return slice(first, int(np.searchsorted(points.t_ns, t_hi_ns, side="right")))


def _cells(xy: FloatArray, origin: FloatArray) -> Int64Array:
    """The ``CELL_M`` cell of each horizontal position, as one integer key."""
    ij = np.floor((xy - origin) / CELL_M).astype(np.int64)
    return ij[:, 0] * 1_000_003 + ij[:, 1]


def _projected(
    xy: FloatArray, columns: FloatArray, cell: Int64Array
) -> tuple[FloatArray, FloatArray, int]:
    """``columns`` with each cell's plane in its points removed (the residual of their
    least squares on ``[1, dn, de]`` per cell, ``dn, de`` from the cell's mean position, a
    small ridge on the slopes where a cell's points lie on one line), each point's cell
    slope of the first column (2,), and the parameters removed (3 per cell)."""
    _, index, count = np.unique(cell, return_inverse=True, return_counts=True)
    cells = count.size
    total = np.stack([np.bincount(index, xy[:, k], cells) for k in range(2)], axis=1)
    X = np.column_stack([np.ones(xy.shape[0]), xy - total[index] / count[index, None]])
    normal = np.zeros((cells, 3, 3))
    np.add.at(normal, index, X[:, :, None] * X[:, None, :])
    normal += np.diag([0.0, RIDGE_M2, RIDGE_M2])
    moments = np.zeros((cells, 3, columns.shape[1]))
    np.add.at(moments, index, X[:, :, None] * columns[:, None, :])
    coefficients = np.asarray(np.linalg.solve(normal, moments), dtype=float)
    out: FloatArray = np.asarray(
        columns - np.einsum("ni,nij->nj", X, coefficients[index]), dtype=float
    )
    slope: FloatArray = coefficients[index, 1:, 0]
    return out, slope, 3 * cells


@dataclass(frozen=True)
class _Fit:
    """One linearisation of a crossing: B's further shift (2,) m, the tilt (2,) rad and
    its information (2, 2) rad^-2, the shared cells."""

    shift: FloatArray
    theta: FloatArray
    information: FloatArray
    cells: int


def _fit_crossing(
    points: _Points, a: slice, b: slice, shift: FloatArray, centre_n: FloatArray
) -> _Fit | None:
    """Least squares of one crossing's shared cells with B's points moved by ``-shift``:
    per cell a plane, then the passes' depth offset, B's further shift (through the cell
    planes' slopes) and the tilt (module docstring)."""
    xy = np.vstack([points.p_n[a, :2], points.p_n[b, :2] - shift])
    in_b = np.r_[np.zeros(a.stop - a.start), np.ones(b.stop - b.start)]
    cell = _cells(xy, centre_n)
    shared = np.isin(cell, np.intersect1d(cell[in_b == 0], cell[in_b == 1]))
    cells = int(np.unique(cell[shared]).size)
    if cells < MIN_CELLS:
        return None
    depth = np.r_[points.p_n[a, 2], points.p_n[b, 2]][shared]
    sensitivity = np.vstack([points.sensitivity[a], points.sensitivity[b]])[shared]
    base = np.column_stack([depth, in_b[shared], -sensitivity])
    _, slope, removed = _projected(xy[shared], base, cell[shared])
    # z_B = h(x_B - shift - delta): d z_B / d delta = -slope
    moved = -slope * in_b[shared, None]
    columns = np.column_stack([depth, in_b[shared], moved, -sensitivity])
    projected, _, _ = _projected(xy[shared], columns, cell[shared])
    y, M = projected[:, 0], projected[:, 1:]
    prior = np.diag([0.0, SHIFT_RIDGE, SHIFT_RIDGE, 0.0, 0.0])
    keep = np.ones(y.size, dtype=bool)
    x = np.zeros(5)
    for _ in range(3):
        normal = M[keep].T @ M[keep] + prior * keep.sum()
        x = np.linalg.solve(normal, M[keep].T @ y[keep])
        residual = y - M @ x
        spread = 1.4826 * float(np.median(np.abs(residual[keep])))
        keep = np.abs(residual) <= OUTLIER_SIGMAS * max(spread, 1e-9)
    dof = int(keep.sum()) - removed - 5
    if dof < MIN_CELLS:
        return None
    normal = M[keep].T @ M[keep] + prior * keep.sum()
    x = np.linalg.solve(normal, M[keep].T @ y[keep])
    s2 = float(np.sum((y[keep] - M[keep] @ x) ** 2)) / dof
    nuisance, tilt = slice(0, 3), slice(3, 5)
    reduced = normal[tilt, tilt] - normal[tilt, nuisance] @ np.linalg.solve(
        normal[nuisance, nuisance], normal[nuisance, tilt]
    )
    return _Fit(shift=x[1:3], theta=x[3:], information=reduced / max(s2, 1e-12), cells=cells)


def _offset(registration: Registration, max_sigma_m: float) -> FloatArray:
    """Pass B's horizontal offset against A where the terrain fixes it: a determined or
    partly determined registration's, or one whose relief fixes both directions to
    ``max_sigma_m`` although its residuals exceed the registration's bound (a tilted DVL
    leaves the two passes' seabeds tilted against each other); else none (a flat seabed,
    where the offset moves no depth)."""
    relief = registration.sigma_major_m <= max_sigma_m
    if registration.status in (DETERMINED, PARTLY_DETERMINED) or relief:
        return np.asarray(registration.offset_n, dtype=float)
    return np.zeros(2)


def _crossing_tilt(points: _Points, crossing: Crossing, max_sigma_m: float) -> _CrossingTilt | None:
    """One crossing's tilt and information, or None when it does not determine it: B's
    shift from the registration refined with the tilt (:data:`SHIFT_ITERATIONS`)."""
    a = _window(points, crossing.pass_a.t_start_ns, crossing.pass_a.t_end_ns)
    b = _window(points, crossing.pass_b.t_start_ns, crossing.pass_b.t_end_ns)
    shift = _offset(crossing.registration, max_sigma_m)
    fit = None
    for _ in range(SHIFT_ITERATIONS):
        fit = _fit_crossing(points, a, b, shift, crossing.centre_n)
        if fit is None:
            return None
        shift = shift + fit.shift
        if float(np.linalg.norm(fit.shift)) < SHIFT_CONVERGED_M:
            break
    assert fit is not None
    eigen = np.linalg.eigvalsh(fit.information)
    if eigen[0] <= MIN_INFORMATION * eigen[-1] or np.abs(fit.theta).max() > MAX_TILT_RAD:
        return None
    return _CrossingTilt(theta=fit.theta, information=fit.information, cells=fit.cells)


def _consistent(tilts: list[_CrossingTilt]) -> list[_CrossingTilt]:
    """``tilts`` without those inconsistent with the rest (:data:`CONSISTENT_CHI2`): each
    against the weighted mean of the others, the worst left out first."""
    tilts = list(tilts)
    while len(tilts) >= 3:
        chi2 = []
        for k, t in enumerate(tilts):
            others = tilts[:k] + tilts[k + 1 :]
            information = sum((o.information for o in others), np.zeros((2, 2)))
            mean = np.linalg.solve(information, sum(o.information @ o.theta for o in others))
            cov = np.linalg.inv(t.information) + np.linalg.inv(information)
            difference = t.theta - mean
            chi2.append(float(difference @ np.linalg.solve(cov, difference)))
        worst = int(np.argmax(chi2))
        if chi2[worst] <= CONSISTENT_CHI2:
            break
        del tilts[worst]
    return tilts


def _combined(tilts: list[_CrossingTilt]) -> tuple[FloatArray, FloatArray, float]:
    """Weighted mean, its covariance scaled by the Birge ratio when above one, the ratio."""
    information = sum((t.information for t in tilts), np.zeros((2, 2)))
    weighted = sum((t.information @ t.theta for t in tilts), np.zeros(2))
    cov: FloatArray = np.linalg.inv(np.asarray(information, dtype=float))
    theta = cov @ weighted
    chi2 = sum(float((t.theta - theta) @ t.information @ (t.theta - theta)) for t in tilts)
    ratio = chi2 / (2.0 * (len(tilts) - 1)) if len(tilts) > 1 else 1.0
    scaled: FloatArray = cov * max(ratio, 1.0)
    return theta, scaled, ratio


def beam_tilt(
    estimate: Estimate,
    dvl: DvlSamples,
    geometry: BeamGeometry,
    mounting: BeamMounting,
    points: SeabedPoints,
    *,
    crossings: tuple[Crossing, ...],
    max_sigma_m: float = RegistrationOptions().max_sigma_m,
) -> BeamTilt:
    """The DVL's tilt about body x and y from the beams of the map's ``points`` (placed
    with ``mounting``) at its ``crossings`` (module docstring)."""
    if len(crossings) > MAX_CROSSINGS:  # spread over the mission, in time order
        picked = np.linspace(0, len(crossings) - 1, MAX_CROSSINGS).round().astype(int)
        crossings = tuple(crossings[k] for k in picked)
    sensitive = tilt_points(estimate, dvl, geometry, mounting, points)
    found = [t for c in crossings if (t := _crossing_tilt(sensitive, c, max_sigma_m)) is not None]
    tilts = _consistent(found)
    if not tilts:
        return BeamTilt(np.zeros(2), np.full((2, 2), math.inf), 0, 0, math.nan, NO_CROSSING)
    theta, cov, ratio = _combined(tilts)
    return BeamTilt(
        theta_b=theta,
        cov=cov,
        crossings=len(tilts),
        cells=sum(t.cells for t in tilts),
        birge_ratio=ratio,
        status=DETERMINED_TILT,
    )
