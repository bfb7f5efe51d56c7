"""The report's terrain loop closure section, from a summary entry."""

from __future__ import annotations

from smoother.report.terrain_loops import loops_section


def _entry() -> dict[str, object]:
    crossovers = {"height_rms_m": 0.05, "offset_rms_m": 0.4}
    rounds = [
        {
            "kernel": k,
            "closures": 10,
            "accepted": a,
            "rejected": 10 - a,
            "largest_change_m": c,
            "change_rms_sigmas": 2.0 * c,
            "moved_rms_m": 5.0 * c,
            "heading_walk_deg_per_sqrt_h": w,
            "solve_s": 2.0,
            "map_s": 1.0,
        }
        for k, a, c, w in (("huber", 10, 0.2, 2.0), ("cauchy", 9, 0.01, 0.55))
    ]
    return {
        "rounds": 2,
        "converged": True,
        "accepted": 9,
        "rejected": 1,
        "crossovers_before": crossovers,
        "crossovers_after": {"height_rms_m": 0.02, "offset_rms_m": None},
        "round_list": rounds,
    }


def test_one_row_per_round_and_the_crossovers_before_and_after() -> None:
    html = loops_section({"isam2": _entry()})
    assert html.startswith('<section id="terrain-loops">')
    assert "isam2: 2 rounds, converged, 9 closures accepted, 1 rejected" in html
    assert html.count("<tr>") == 3  # the header and two rounds
    assert (
        "<td>cauchy</td><td>10</td><td>9</td><td>1</td><td>0.02</td><td>0.010</td>"
        "<td>0.050</td><td>0.55</td>" in html
    )
    assert "0.050 m before, 0.020 m after" in html and "0.400 m before, - m after" in html


def test_nothing_without_terrain_loops() -> None:
    assert loops_section({}) == ""
