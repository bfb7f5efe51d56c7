"""The report's terrain loop closure section: the rounds of ``reconstruct --terrain-loops``
(the ``terrain_loops`` entry of summary.json, docs/terrain-loops.md) in one table, and the
map's crossover statistics before and after."""

from __future__ import annotations

from collections.abc import Mapping
from html import escape
from typing import Any


def _number(value: object, digits: int) -> str:
    return "-" if not isinstance(value, int | float) else f"{value:.{digits}f}"


def loops_section(entries: Mapping[str, Mapping[str, Any]]) -> str:
    """``<section id="terrain-loops">`` for each estimator's ``terrain_loops`` entry."""
    if not entries:
        return ""
    parts = [
        '<section id="terrain-loops"><h2>Terrain loop closures</h2>',
        "<p>The crossovers' registered offsets as constraints between the passes, in rounds "
        "(smooth, map, register, close) until the offsets stop changing; a closure the "
        "robust kernel leaves at a negligible weight is rejected (docs/terrain-loops.md).</p>",
    ]
    for name, entry in entries.items():
        before, after = entry["crossovers_before"], entry["crossovers_after"]
        parts.append(
            f"<h3>{escape(name)}: {entry['rounds']} rounds, "
            f"{'converged' if entry['converged'] else 'not converged'}, "
            f"{entry['accepted']} closures accepted, {entry['rejected']} rejected</h3>"
        )
        rows = [
            "<tr><th>round</th><th>kernel</th><th>closures</th><th>accepted</th>"
            "<th>rejected</th><th>change RMS [sigma]</th><th>largest change [m]</th>"
            "<th>keyframes moved RMS [m]</th><th>heading error walk [deg/sqrt(h)]</th>"
            "<th>solve [s]</th><th>map [s]</th></tr>"
        ]
        for k, loop_round in enumerate(entry["round_list"], start=1):
            rows.append(
                f"<tr><td>{k}</td><td>{escape(loop_round['kernel'])}</td>"
                f"<td>{loop_round['closures']}</td><td>{loop_round['accepted']}</td>"
                f"<td>{loop_round['rejected']}</td>"
                f"<td>{_number(loop_round['change_rms_sigmas'], 2)}</td>"
                f"<td>{_number(loop_round['largest_change_m'], 3)}</td>"
                f"<td>{_number(loop_round.get('moved_rms_m'), 3)}</td>"
                f"<td>{_number(loop_round.get('heading_walk_deg_per_sqrt_h'), 2)}</td>"
                f"<td>{_number(loop_round['solve_s'], 1)}</td>"
                f"<td>{_number(loop_round['map_s'], 1)}</td></tr>"
            )
        parts.append(f"<table>{''.join(rows)}</table>")
        parts.append(
            "<p>Crossover height RMS "
            f"{_number(before['height_rms_m'], 3)} m before, "
            f"{_number(after['height_rms_m'], 3)} m after; determined offsets' RMS "
            f"{_number(before['offset_rms_m'], 3)} m before, "
            f"{_number(after['offset_rms_m'], 3)} m after.</p>"
        )
    parts.append("</section>")
    return "\n".join(parts)
