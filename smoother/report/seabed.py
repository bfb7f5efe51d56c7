"""The report's seabed section: the bathymetry with the track and the crossings, the
per-crossing offsets, and the crossover table. A comparison (several maps) draws the maps
side by side on one depth scale and every estimator's determined offsets in one figure.

Positions are local NED metres, East right and North up as in the top view; crossings
are numbered in the order of :attr:`~smoother.mapping.seabed_map.SeabedMap.crossings`.
A determined offset is drawn with its 1-sigma ellipse; the others are grey.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from html import escape

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import Normalize
from matplotlib.image import AxesImage
from matplotlib.patches import Ellipse

from smoother.estimate import Estimate
from smoother.mapping.beam_tilt import DETERMINED_TILT
from smoother.mapping.registration import DETERMINED, PARTLY_DETERMINED, Registration
from smoother.mapping.seabed_map import SeabedMap, crossover_summary
from smoother.report.figures import Figure, _finish, _new_figure

_STATUS_COLOURS = {DETERMINED: "tab:red", PARTLY_DETERMINED: "tab:orange"}
_UNDETERMINED = "0.55"
#: The names of this section's figures (the page shows them inside the seabed section).
FIGURE_NAMES = frozenset({"seabed-map", "seabed-maps", "crossover-offsets"})


def is_seabed(figure: Figure) -> bool:
    """Whether ``figure`` is one of the seabed section's."""
    return figure.name in FIGURE_NAMES


def _draw_map(
    ax: Axes, seabed: SeabedMap, estimate: Estimate, norm: Normalize, marker_size: float
) -> AxesImage:
    """The gridded mean depth of ``seabed`` (on the depth scale ``norm``), the estimate's
    track and the numbered crossings, into ``ax``."""
    spec = seabed.grid.spec
    extent = (
        spec.east0,
        spec.east0 + spec.shape[1] * spec.cell_m,
        spec.north0,
        spec.north0 + spec.shape[0] * spec.cell_m,
    )
    image = ax.imshow(
        seabed.grid.mean,
        origin="lower",
        extent=extent,
        cmap="viridis_r",
        norm=norm,
        interpolation="nearest",
    )
    ax.plot(estimate.p_n[:, 1], estimate.p_n[:, 0], color="white", lw=0.8, label="track")
    for k, crossing in enumerate(seabed.crossings, start=1):
        colour = _STATUS_COLOURS.get(crossing.registration.status, _UNDETERMINED)
        east, north = crossing.centre_n[1], crossing.centre_n[0]
        ax.plot(east, north, "o", ms=marker_size, mfc="none", mec=colour, mew=2)
        ax.annotate(str(k), (east, north), color=colour, ha="center", va="center", fontsize=8)
    return image


def _depth_scale(maps: Iterable[SeabedMap]) -> Normalize:
    """One depth scale for every map: the 1st to 99th percentile of their filled cells."""
    depths = np.concatenate([m.grid.mean[m.grid.count > 0] for m in maps])
    if depths.size == 0:
        return Normalize()
    low, high = np.percentile(depths, [1.0, 99.0])
    return Normalize(vmin=float(low), vmax=float(max(high, low + 1e-3)))


_STATUS_NOTE = (
    "circles mark the crossings (red: offset determined, orange: in one direction only, "
    "grey: not determined)"
)


def bathymetry_figure(seabed: SeabedMap, estimate: Estimate) -> Figure:
    """The gridded mean depth, the estimate's track and the crossings."""
    fig = _new_figure(8.0)
    ax = fig.add_subplot()
    image = _draw_map(ax, seabed, estimate, Normalize(), 14.0)
    fig.colorbar(image, ax=ax, label="depth [m]", shrink=0.8)
    ax.set_xlabel("East [m]")
    ax.set_ylabel("North [m]")
    ax.set_aspect("equal", adjustable="datalim")
    caption = (
        f"Mean depth per {seabed.grid.spec.cell_m:g} m cell from {len(seabed.points)} beam "
        f"echoes ({seabed.estimator}); {_STATUS_NOTE}: {len(seabed.crossings)} crossings."
    )
    return _finish(fig, "seabed-map", f"Seabed map ({seabed.estimator})", caption)


#: Panels per row of the maps of a comparison.
_PANEL_COLUMNS = 3


def bathymetry_panels(maps: Mapping[str, SeabedMap], estimates: Mapping[str, Estimate]) -> Figure:
    """The maps of several estimates side by side on one depth scale, each panel on its own
    axes (an estimate that drifted tens of metres would shrink the others): where an
    estimate drifts between passes, its map smears and its crossings disagree."""
    names = [name for name in maps if name in estimates]
    columns = min(_PANEL_COLUMNS, len(names))
    rows = math.ceil(len(names) / columns)
    fig = _new_figure(0.8 + 3.6 * rows)
    axes = fig.subplots(rows, columns, squeeze=False)
    norm = _depth_scale(maps[name] for name in names)
    image = None
    for ax, name in zip(axes.flat, names, strict=False):
        image = _draw_map(ax, maps[name], estimates[name], norm, 9.0)
        ax.set_title(f"{name}: {len(maps[name].crossings)} crossings", fontsize=10)
        ax.set_aspect("equal", adjustable="datalim")
    for ax in list(axes.flat)[len(names) :]:
        ax.set_visible(False)
    for ax in axes.flat:
        ax.set_xlabel("East [m]", fontsize=9)
        ax.set_ylabel("North [m]", fontsize=9)
    if image is not None:
        fig.colorbar(image, ax=axes, label="depth [m]", shrink=0.6)
    cell = maps[names[0]].grid.spec.cell_m
    caption = (
        f"Mean depth per {cell:g} m cell of each estimator's map, on one depth scale, with "
        f"its track; {_STATUS_NOTE}, numbered as in its crossings table."
    )
    return _finish(fig, "seabed-maps", "Seabed maps per estimator", caption)


def _draw_offset(ax: Axes, registration: Registration, colour: str) -> None:
    """One registered offset (East right, North up) with its 1-sigma ellipse when finite."""
    north, east = registration.offset_n
    ax.plot(east, north, "o", color=colour)
    if np.all(np.isfinite(registration.cov_n)):
        values, vectors = np.linalg.eigh(registration.cov_n[::-1, ::-1])  # east, north axes
        angle = math.degrees(math.atan2(vectors[1, 1], vectors[0, 1]))
        width, height = 2.0 * np.sqrt(np.maximum(values[::-1], 0.0))
        ax.add_patch(Ellipse((east, north), width, height, angle=angle, fill=False, color=colour))


def _offset_axes(ax: Axes) -> None:
    """Axes of an offsets figure: East right, North up, equal scales, the origin marked."""
    ax.axhline(0.0, color="0.8", lw=0.8)
    ax.axvline(0.0, color="0.8", lw=0.8)
    ax.set_xlabel("offset East [m]")
    ax.set_ylabel("offset North [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)


def offsets_figure(seabed: SeabedMap) -> Figure:
    """Each crossing's registered horizontal offset (pass B against pass A) with 1 sigma."""
    fig = _new_figure(5.0)
    ax = fig.add_subplot()
    for k, crossing in enumerate(seabed.crossings, start=1):
        r = crossing.registration
        colour = _STATUS_COLOURS.get(r.status, _UNDETERMINED)
        north, east = r.offset_n
        _draw_offset(ax, r, colour)
        ax.annotate(str(k), (east, north), textcoords="offset points", xytext=(5, 5), fontsize=8)
    _offset_axes(ax)
    caption = (
        "Where the later pass puts the seabed against the earlier one at each crossing "
        "(its navigation error minus the earlier pass's), with the registration's 1-sigma "
        "ellipse from the terrain's slopes; numbers as in the map."
    )
    return _finish(fig, "crossover-offsets", "Crossover offsets", caption)


def offsets_comparison_figure(maps: Mapping[str, SeabedMap], colours: Mapping[str, str]) -> Figure:
    """The registered offsets of every estimator's crossings in its colour, those the
    terrain determines (both directions) only, with 1-sigma ellipses."""
    fig = _new_figure(5.5)
    ax = fig.add_subplot()
    for name, seabed in maps.items():
        colour = colours.get(name, _UNDETERMINED)
        shown = [c for c in seabed.crossings if c.registration.status == DETERMINED]
        for crossing in shown:
            _draw_offset(ax, crossing.registration, colour)
        ax.plot([], [], "o", color=colour, label=f"{name} ({len(shown)})")
    _offset_axes(ax)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    caption = (
        "Per estimator, where the later pass puts the seabed against the earlier one at each "
        "crossing whose offset the terrain determines (the difference of the two passes' "
        "navigation errors, measured without a reference), with the 1-sigma ellipses; in "
        "brackets how many."
    )
    return _finish(fig, "crossover-offsets", "Crossover offsets per estimator", caption)


def crossings_table(seabed: SeabedMap, t0_ns: int) -> str:
    """One row per crossing: the passes' times, the height check, the registration."""
    rows = []
    for k, c in enumerate(seabed.crossings, start=1):
        r = c.registration
        sigma = "n/a" if not math.isfinite(r.sigma_major_m) else f"{r.sigma_major_m:.3f}"
        rows.append(
            "<tr>"
            f"<th>{k}</th><td>{(c.pass_a.t_closest_ns - t0_ns) * 1e-9:.0f}</td>"
            f"<td>{(c.pass_b.t_closest_ns - t0_ns) * 1e-9:.0f}</td>"
            f"<td>{c.height.cells}</td><td>{c.height.rms_m:.3f}</td>"
            f"<td>{c.height.robust_spread_m:.3f}</td>"
            f"<td>{r.offset_n[0]:.2f}</td><td>{r.offset_n[1]:.2f}</td><td>{sigma}</td>"
            f"<td>{escape(r.status)}</td></tr>"
        )
    head = (
        "<tr><th>#</th><th>pass A [s]</th><th>pass B [s]</th><th>common cells</th>"
        "<th>height RMS [m]</th><th>robust spread [m]</th><th>offset N [m]</th>"
        "<th>offset E [m]</th><th>1-sigma, worse axis [m]</th><th>status</th></tr>"
    )
    return (
        '<div class="scroll"><table class="metrics">'
        f"<thead>{head}</thead><tbody>{''.join(rows)}</tbody></table></div>"
    )


def _tilt_cell(seabed: SeabedMap) -> str:
    """The DVL's tilt from the crossings with its 1-sigma, whether the beams were placed
    with it (docs/mapping.md), or why there is none."""
    tilt = seabed.tilt
    if tilt is None:
        return "not looked for"
    if tilt.residual.status != DETERMINED_TILT:
        return escape(tilt.residual.status)
    x, y = np.degrees(tilt.theta_b)
    sx, sy = np.degrees(tilt.residual.sigma_b)
    applied = "applied" if tilt.applied_b.any() else "not applied"
    return f"{x:.3f} &plusmn; {sx:.3f}, {y:.3f} &plusmn; {sy:.3f} ({applied})"


def crossover_rows(maps: Mapping[str, SeabedMap]) -> str:
    """Per estimator: crossings, determined, pooled height RMS, offset RMS (a comparison's
    consistency without truth)."""
    rows = []
    for name, seabed in maps.items():
        s = crossover_summary(seabed.crossings)

        def cell(value: object) -> str:
            return "n/a" if value is None else f"{value:.3f}"

        rows.append(
            f"<tr><th>{escape(name)}</th><td>{s['count']}</td><td>{s['determined']}</td>"
            f"<td>{cell(s['height_rms_m'])}</td><td>{cell(s['height_robust_spread_m'])}</td>"
            f"<td>{cell(s['offset_rms_m'])}</td><td>{_tilt_cell(seabed)}</td></tr>"
        )
    head = (
        "<tr><th>estimator</th><th>crossings</th><th>offset determined</th>"
        "<th>height RMS [m]</th><th>robust spread [m]</th><th>offset RMS [m]</th>"
        "<th>DVL tilt about body x, y [deg]</th></tr>"
    )
    return (
        '<div class="scroll"><table class="metrics">'
        f"<thead>{head}</thead><tbody>{''.join(rows)}</tbody></table></div>"
    )
