"""Where the mission's passes see the same seabed, and how well they agree.

A report's footprint is the horizontal mean of its beams' seabed points; its radius the
beams' mean distance from it. Two reports form a candidate pair when their footprints
are closer than the median radius (a k-d tree over the footprints) and their times
differ by more than ``min_separation_s``. The pairs, binned by (earlier time, later
time) into ``link_s`` bins, fall into connected groups: each group is one crossing of
pass A (the earlier reports) and pass B (the later ones), centred on the pairs' mean
position.

Per crossing, each pass's patch is its points within ``patch_radius_m`` of the centre
and within ``link_s`` of its reports in the group. On the common ``cell_m`` cells of
both patches the depth difference B - A gives the height check (count, median, RMS,
robust spread 1.4826 MAD); :func:`~smoother.mapping.registration.register_patches`
gives the horizontal offset of B against A and how well the terrain fixes it.
:func:`recheck_crossings` checks the same crossings again on the same beams placed
otherwise (the DVL's tilt applied, :mod:`smoother.mapping.beam_tilt`), each registration
from its earlier offset.

For a loop closure between the passes (the smoother's keyframes nearest
``t_closest_ns`` of each pass), ``registration.offset_n`` estimates
``e_B - e_A``: the horizontal navigation error of pass B minus that of pass A
(``p_B - p_A`` of the two poses is too large by it), with covariance ``cov_n``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage
from scipy.spatial import cKDTree

from smoother.mapping.grid import GridSpec, grid_points
from smoother.mapping.points import SeabedPoints
from smoother.mapping.registration import (
    DETERMINED,
    PARTLY_DETERMINED,
    Registration,
    RegistrationOptions,
    register_patches,
)

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

#: A crossing checked again from an earlier registration's offset is registered this far
#: around it, m: beams placed otherwise by a fraction of a degree move the seabed by
#: centimetres.
SEEDED_SEARCH_M = 0.5


@dataclass(frozen=True)
class CrossoverOptions:
    """Pairs' least time separation (s), the bin of the grouping (s), the patch radius
    (m), the height check's cell (m), the fewest pairs of a crossing, the search radius's
    floor and ceiling (m) and the registration's own options."""

    min_separation_s: float = 60.0
    link_s: float = 10.0
    patch_radius_m: float = 9.0
    cell_m: float = 0.5
    min_pairs: int = 5
    search_min_m: float = 5.0
    search_max_m: float = 12.0
    registration: RegistrationOptions = field(default_factory=RegistrationOptions)


@dataclass(frozen=True)
class PassWindow:
    """One pass's part of a crossing: its patch's first and last stamps and the stamp of
    its report nearest the centre (ns), the patch's points and mean horizontal sigma (m)."""

    t_start_ns: int
    t_end_ns: int
    t_closest_ns: int
    points: int
    sigma_h_m: float

    def to_json(self) -> dict[str, object]:
        """Plain values for summary.json."""
        return {
            "t_start_ns": self.t_start_ns,
            "t_end_ns": self.t_end_ns,
            "t_closest_ns": self.t_closest_ns,
            "points": self.points,
            "sigma_h_m": self.sigma_h_m,
        }


@dataclass(frozen=True)
class HeightCheck:
    """Depth of pass B minus pass A on their common cells (m), before registration."""

    cells: int
    median_m: float
    rms_m: float
    robust_spread_m: float

    def to_json(self) -> dict[str, object]:
        """Plain values for summary.json."""
        return {
            "cells": self.cells,
            "median_m": self.median_m,
            "rms_m": self.rms_m,
            "robust_spread_m": self.robust_spread_m,
        }


@dataclass(frozen=True)
class Crossing:
    """One crossing: where (``centre_n``, m north, east), the two passes, the height check
    and the registration of B against A."""

    centre_n: FloatArray
    pass_a: PassWindow
    pass_b: PassWindow
    height: HeightCheck
    registration: Registration

    def to_json(self) -> dict[str, object]:
        """Plain values for summary.json."""
        return {
            "centre_n_m": self.centre_n.tolist(),
            "pass_a": self.pass_a.to_json(),
            "pass_b": self.pass_b.to_json(),
            "height": self.height.to_json(),
            "registration": self.registration.to_json(),
        }


def _footprints(points: SeabedPoints) -> tuple[FloatArray, FloatArray, Int64Array]:
    """Per report with points (points are in report order): its footprint centre (K, 2),
    radius (K,) and stamp (K,)."""
    _, first, counts = np.unique(points.ping, return_index=True, return_counts=True)
    index = np.repeat(np.arange(first.size), counts)
    xy = points.p_n[:, :2]
    centre = np.stack([np.bincount(index, xy[:, k]) / counts for k in range(2)], axis=1)
    radius = np.bincount(index, np.linalg.norm(xy - centre[index], axis=1)) / counts
    return centre, radius, points.t_ns[first]


def find_crossings(points: SeabedPoints, options: CrossoverOptions | None = None) -> list[Crossing]:
    """Every crossing of the mission's passes with its checks (module docstring)."""
    options = options or CrossoverOptions()
    if len(points) == 0:
        return []
    centre, radius, t_ns = _footprints(points)
    reach = float(np.median(radius))
    if not math.isfinite(reach) or reach <= 0.0:
        return []
    pairs = cKDTree(centre).query_pairs(reach, output_type="ndarray")
    if pairs.size == 0:
        return []
    t_s = (t_ns - t_ns[0]) * 1e-9
    t_first, t_second = t_s[pairs[:, 0]], t_s[pairs[:, 1]]
    keep = np.abs(t_second - t_first) > options.min_separation_s  # most pairs: one pass
    pairs, in_order = pairs[keep], (t_first <= t_second)[keep]
    early = np.where(in_order, pairs[:, 0], pairs[:, 1])
    late = np.where(in_order, pairs[:, 1], pairs[:, 0])
    if early.size == 0:
        return []
    bins = int(t_s[-1] // options.link_s) + 1
    bin_a = (t_s[early] // options.link_s).astype(np.int64)
    bin_b = (t_s[late] // options.link_s).astype(np.int64)
    occupied = np.zeros((bins, bins), dtype=bool)
    occupied[bin_a, bin_b] = True
    labels, count = ndimage.label(occupied, structure=np.ones((3, 3), dtype=int))
    group = labels[bin_a, bin_b]  # 1 .. count: every pair's bin is occupied
    order = np.argsort(group, kind="stable")
    sizes = np.bincount(group, minlength=count + 1)[1:]
    starts = np.cumsum(sizes) - sizes
    crossings = []
    for start, size in zip(starts, sizes, strict=True):
        if size < options.min_pairs:
            continue
        members = order[start : start + size]
        crossing = _crossing(
            points,
            t_ns=t_ns,
            centre=centre,
            early=early[members],
            late=late[members],
            options=options,
        )
        if crossing is not None:
            crossings.append(crossing)
    crossings.sort(key=lambda c: (c.pass_b.t_closest_ns, c.pass_a.t_closest_ns))
    return crossings


def _patch(
    points: SeabedPoints, centre_n: FloatArray, t_lo_ns: int, t_hi_ns: int, radius_m: float
) -> SeabedPoints:
    """The points stamped within ``[t_lo_ns, t_hi_ns]`` (they are in time order) closer
    than ``radius_m`` to ``centre_n`` horizontally."""
    first = int(np.searchsorted(points.t_ns, t_lo_ns, side="left"))
    end = int(np.searchsorted(points.t_ns, t_hi_ns, side="right"))
    window = np.arange(first, end)
    near = np.linalg.norm(points.p_n[window, :2] - centre_n, axis=1) < radius_m
    return points.rows(window[near])


def _window(patch: SeabedPoints, centre_n: FloatArray) -> PassWindow:
    closest = int(np.argmin(np.linalg.norm(patch.p_n[:, :2] - centre_n, axis=1)))
    return PassWindow(
        t_start_ns=int(patch.t_ns[0]),
        t_end_ns=int(patch.t_ns[-1]),
        t_closest_ns=int(patch.t_ns[closest]),
        points=len(patch),
        sigma_h_m=float(np.mean(patch.sigma_h)),
    )


def height_check(a: SeabedPoints, b: SeabedPoints, cell_m: float) -> HeightCheck:
    """Depth of B minus A on the common ``cell_m`` cells (module docstring)."""
    spec = GridSpec.covering(np.vstack([a.p_n, b.p_n]), cell_m)
    grid_a = grid_points(a.p_n, a.sigma_v, spec)
    grid_b = grid_points(b.p_n, b.sigma_v, spec)
    both = (grid_a.count > 0) & (grid_b.count > 0)
    d = (grid_b.mean - grid_a.mean)[both]
    if d.size == 0:
        return HeightCheck(0, math.nan, math.nan, math.nan)
    median = float(np.median(d))
    return HeightCheck(
        cells=int(d.size),
        median_m=median,
        rms_m=float(np.sqrt(np.mean(d**2))),
        robust_spread_m=float(1.4826 * np.median(np.abs(d - median))),
    )


def _crossing(
    points: SeabedPoints,
    *,
    t_ns: Int64Array,
    centre: FloatArray,
    early: Int64Array,
    late: Int64Array,
    options: CrossoverOptions,
) -> Crossing | None:
    """The crossing of one group of footprint pairs, or None when a patch is empty."""
    centre_n = np.mean(0.5 * (centre[early] + centre[late]), axis=0)
    link_ns = round(options.link_s * 1e9)
    a = _patch(
        points,
        centre_n,
        int(t_ns[early].min()) - link_ns,
        int(t_ns[early].max()) + link_ns,
        options.patch_radius_m,
    )
    b = _patch(
        points,
        centre_n,
        int(t_ns[late].min()) - link_ns,
        int(t_ns[late].max()) + link_ns,
        options.patch_radius_m,
    )
    if len(a) < 10 or len(b) < 10:
        return None
    return _checked(a, b, centre_n, options, seed_n=None)


def _checked(
    a: SeabedPoints,
    b: SeabedPoints,
    centre_n: FloatArray,
    options: CrossoverOptions,
    seed_n: FloatArray | None,
) -> Crossing:
    """The crossing of patches ``a`` and ``b``: height check and registration, the latter
    within :data:`SEEDED_SEARCH_M` of ``seed_n`` from its best coarse shift where given."""
    pass_a, pass_b = _window(a, centre_n), _window(b, centre_n)
    if seed_n is None:
        spread = math.hypot(pass_a.sigma_h_m, pass_b.sigma_h_m)
        search = min(max(options.search_min_m, 4.0 * spread), options.search_max_m)
        registration = register_patches(a.p_n, b.p_n, search_m=search, options=options.registration)
    else:
        one = replace(options.registration, candidates=1)
        near = register_patches(
            a.p_n, b.p_n - np.r_[seed_n, 0.0], search_m=SEEDED_SEARCH_M, options=one
        )
        registration = replace(near, offset_n=near.offset_n + seed_n)
    return Crossing(
        centre_n=centre_n,
        pass_a=pass_a,
        pass_b=pass_b,
        height=height_check(a, b, options.cell_m),
        registration=registration,
    )


def recheck_crossings(
    points: SeabedPoints, crossings: Sequence[Crossing], options: CrossoverOptions | None = None
) -> list[Crossing]:
    """``crossings`` (of an earlier map of the same trajectory) checked again on ``points``,
    the same beams placed otherwise by a fraction of a degree: each pass's patch is its
    points in the pass's window within ``patch_radius_m`` of the centre, the height check
    is made again, and the registration too, within :data:`SEEDED_SEARCH_M` of the earlier
    offset where that was (partly) determined (it looked for distant alternatives already),
    over the whole search where the terrain's relief fixed it but the fit's residuals or
    an ambiguity failed it, and kept as it was where the relief did not fix it."""
    options = options or CrossoverOptions()
    checked = []
    for crossing in crossings:
        a = _patch(
            points,
            crossing.centre_n,
            crossing.pass_a.t_start_ns,
            crossing.pass_a.t_end_ns,
            options.patch_radius_m,
        )
        b = _patch(
            points,
            crossing.centre_n,
            crossing.pass_b.t_start_ns,
            crossing.pass_b.t_end_ns,
            options.patch_radius_m,
        )
        if len(a) < 10 or len(b) < 10:
            continue
        earlier = crossing.registration
        if earlier.status in (DETERMINED, PARTLY_DETERMINED):
            seed = np.asarray(earlier.offset_n, dtype=float)
            checked.append(_checked(a, b, crossing.centre_n, options, seed))
        elif earlier.sigma_major_m <= options.registration.max_sigma_m:
            # relief enough, but the fit's residuals or a second solution failed it: the
            # beams placed otherwise may fit, so the whole search again
            checked.append(_checked(a, b, crossing.centre_n, options, None))
        else:  # no relief to fix the offset: nor a few centimetres on
            checked.append(replace(crossing, height=height_check(a, b, options.cell_m)))
    return checked
