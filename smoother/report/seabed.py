"""The report's seabed section: the bathymetry with the track and the crossings, the
per-crossing offsets, and the crossover table (per estimator in a comparison).

Positions are local NED metres, East right and North up as in the top view; crossings
are numbered in the order of :attr:`~smoother.mapping.seabed_map.SeabedMap.crossings`.
A determined offset is drawn with its 1-sigma ellipse; the others are grey.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from html import escape

import numpy as np
from matplotlib.patches import Ellipse

from smoother.estimate import Estimate
from smoother.mapping.registration import DETERMINED
from smoother.mapping.seabed_map import SeabedMap, crossover_summary
from smoother.report.figures import Figure, _finish, _new_figure

_STATUS_COLOURS = {DETERMINED: "tab:red", "partly determined": "tab:orange"}
_UNDETERMINED = "0.55"


def bathymetry_figure(seabed: SeabedMap, estimate: Estimate) -> Figure:
    """The gridded mean depth, the estimate's track and the crossings."""
    fig = _new_figure(8.0)
    ax = fig.add_subplot()
    grid = seabed.grid
    spec = grid.spec
    extent = (
        spec.east0,
        spec.east0 + spec.shape[1] * spec.cell_m,
        spec.north0,
        spec.north0 + spec.shape[0] * spec.cell_m,
    )
    image = ax.imshow(
        grid.mean, origin="lower", extent=extent, cmap="viridis_r", interpolation="nearest"
    )
    fig.colorbar(image, ax=ax, label="depth [m]", shrink=0.8)
    ax.plot(estimate.p_n[:, 1], estimate.p_n[:, 0], color="white", lw=0.8, label="track")
    for k, crossing in enumerate(seabed.crossings, start=1):
        colour = _STATUS_COLOURS.get(crossing.registration.status, _UNDETERMINED)
        east, north = crossing.centre_n[1], crossing.centre_n[0]
        ax.plot(east, north, "o", ms=14, mfc="none", mec=colour, mew=2)
        ax.annotate(str(k), (east, north), color=colour, ha="center", va="center", fontsize=8)
    ax.set_xlabel("East [m]")
    ax.set_ylabel("North [m]")
    ax.set_aspect("equal", adjustable="datalim")
    caption = (
        f"Mean depth per {spec.cell_m:g} m cell from {len(seabed.points)} beam echoes "
        f"({seabed.estimator}); circles mark the {len(seabed.crossings)} crossings (red: "
        "offset determined, orange: in one direction only, grey: not determined)."
    )
    return _finish(fig, "seabed-map", f"Seabed map ({seabed.estimator})", caption)


def offsets_figure(seabed: SeabedMap) -> Figure:
    """Each crossing's registered horizontal offset (pass B against pass A) with 1 sigma."""
    fig = _new_figure(5.0)
    ax = fig.add_subplot()
    for k, crossing in enumerate(seabed.crossings, start=1):
        r = crossing.registration
        colour = _STATUS_COLOURS.get(r.status, _UNDETERMINED)
        north, east = r.offset_n
        ax.plot(east, north, "o", color=colour)
        ax.annotate(str(k), (east, north), textcoords="offset points", xytext=(5, 5), fontsize=8)
        if np.all(np.isfinite(r.cov_n)):
            values, vectors = np.linalg.eigh(r.cov_n[::-1, ::-1])  # east, north axes
            angle = math.degrees(math.atan2(vectors[1, 1], vectors[0, 1]))
            width, height = 2.0 * np.sqrt(np.maximum(values[::-1], 0.0))
            ax.add_patch(
                Ellipse((east, north), width, height, angle=angle, fill=False, color=colour)
            )
    ax.axhline(0.0, color="0.8", lw=0.8)
    ax.axvline(0.0, color="0.8", lw=0.8)
    ax.set_xlabel("offset East [m]")
    ax.set_ylabel("offset North [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    caption = (
        "Where the later pass puts the seabed against the earlier one at each crossing "
        "(its navigation error minus the earlier pass's), with the registration's 1-sigma "
        "ellipse from the terrain's slopes; numbers as in the map."
    )
    return _finish(fig, "crossover-offsets", "Crossover offsets", caption)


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
            f"<td>{cell(s['offset_rms_m'])}</td></tr>"
        )
    head = (
        "<tr><th>estimator</th><th>crossings</th><th>offset determined</th>"
        "<th>height RMS [m]</th><th>robust spread [m]</th><th>offset RMS [m]</th></tr>"
    )
    return (
        '<div class="scroll"><table class="metrics">'
        f"<thead>{head}</thead><tbody>{''.join(rows)}</tbody></table></div>"
    )
