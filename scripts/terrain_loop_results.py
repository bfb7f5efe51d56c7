"""Terrain loop closures on the simulated loop-survey (docs/results.md, "Terrain loop closures").

    PYTHONPATH=. python scripts/terrain_loop_results.py --seeds 1 2 3 [--duration 3600]
        [--inject-wrong] [--grid-phases 1]

Simulates the survey (A50 message with beam ranges) per seed, runs the smoother once and
with terrain loop closures (the first smoothing of
:func:`smoother.pipeline.terrain_loops.smooth_with_terrain_loops` is the plain smoother's
run) and prints a Markdown table: the horizontal error against the truth (RMS over the
keyframes, final), the map's crossover height RMS, the rounds, the closures accepted and
rejected in the last round, and the run times (s). ``--inject-wrong`` runs the closures a
third time with about one registration in ten offset by 5 m along its closure's first
direction (``tests/pipeline/wrong_registrations.py``, shared with
the tests) and a fourth with those closures left out (what a perfect rejection gives:
the clean run minus the information of those crossings), a row each. ``--grid-phases``
sets the registrations' grid phases
(:class:`smoother.mapping.registration.RegistrationOptions`) in the rounds' maps (default
4, the rounds' own: :func:`smoother.pipeline.terrain_loops.loop_map_options`).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from smoother.estimate import Estimate, EstimatorOptions
from smoother.pipeline.terrain_loops import (
    TerrainLoopOptions,
    TerrainLoopRun,
    loop_map_options,
    smooth_with_terrain_loops,
)
from smoother.simulate import DvlMessage, run_scenario
from smoother.simulate.mission import Simulation
from tests.pipeline.wrong_registrations import inject_wrong_registrations, is_wrong


def horizontal_errors(estimate: Estimate, sim: Simulation) -> tuple[float, float]:
    """RMS and final horizontal error (m) of ``estimate`` against the simulation's truth."""
    truth = sim.truth.at(estimate.t_ns).p_n
    error = np.linalg.norm(estimate.p_n[:, :2] - truth[:, :2], axis=1)
    return float(np.sqrt(np.mean(error**2))), float(error[-1])


def _row(seed: int, label: str, estimate: Estimate, sim: Simulation, run: TerrainLoopRun) -> str:
    summary = run.to_json()
    without = label == "without"
    height = summary["crossovers_before" if without else "crossovers_after"]
    rms, final = horizontal_errors(estimate, sim)
    loops = (
        "- | - | -"
        if without
        else f"{summary['rounds']} | {summary['accepted']} / {summary['rejected']} | "
        f"{'yes' if summary['converged'] else 'no'}"
    )
    seconds = run.smooth_s if without else run.total_s
    return (
        f"| {seed} | {label} | {rms:.3f} | {final:.3f} | {height['height_rms_m']:.3f} | "
        f"{height['count']} / {height['determined']} | {loops} | {seconds:.0f} |"
    )


def rows(
    seed: int,
    sim: Simulation,
    run: TerrainLoopRun,
    injected: TerrainLoopRun | None,
    left_out: TerrainLoopRun | None,
) -> list[str]:
    """The table's rows of one seed: without, with closures, with 10 % wrong ones, and
    with those crossings left out."""
    out = [
        _row(seed, "without", run.first_estimate, sim, run),
        _row(seed, "with", run.estimate, sim, run),
    ]
    if injected is not None:
        out.append(_row(seed, "with, 10 % wrong by 5 m", injected.estimate, sim, injected))
    if left_out is not None:
        out.append(_row(seed, "with, those 10 % left out", left_out.estimate, sim, left_out))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--duration", type=float, default=None, help="s (default: the scenario's)")
    parser.add_argument("--scenario", default="loop-survey")
    parser.add_argument("--inject-wrong", action="store_true")
    parser.add_argument("--grid-phases", type=int, choices=(1, 2, 4), default=4)
    args = parser.parse_args()
    base = loop_map_options()
    registration = replace(base.crossovers.registration, grid_phases=args.grid_phases)
    loops = TerrainLoopOptions(
        map=replace(base, crossovers=replace(base.crossovers, registration=registration))
    )
    table = []
    for seed in args.seeds:
        started = time.perf_counter()
        sim = run_scenario(
            args.scenario, seed=seed, duration_s=args.duration, dvl_message=DvlMessage.A50
        )
        simulated = time.perf_counter() - started
        run = smooth_with_terrain_loops(sim.sensor_data, sim.config, EstimatorOptions(), loops)
        summary = run.to_json()
        seconds = ", ".join(
            f"round {k}: solve {r['solve_s']:.1f} s, map {r['map_s']:.1f} s"
            for k, r in enumerate(summary["round_list"], start=1)
        )
        print(
            f"# seed {seed}: simulated in {simulated:.0f} s, smoother {run.smooth_s:.1f} s, "
            f"with closures {run.total_s:.1f} s ({run.total_s / run.smooth_s:.2f} x); {seconds}",
            flush=True,
        )
        injected = left_out = None
        if args.inject_wrong:
            with inject_wrong_registrations():
                injected = smooth_with_terrain_loops(
                    sim.sensor_data, sim.config, EstimatorOptions(), loops
                )
            last = injected.rounds[-1] if injected.rounds else None
            verdicts = [] if last is None else list(zip(last.closures, last.accepted, strict=True))
            wrong = [ok for c, ok in verdicts if is_wrong(c.pair)]
            honest = [ok for c, ok in verdicts if not is_wrong(c.pair)]
            print(
                f"# seed {seed}: last round {len(wrong)} wrong closures of {len(verdicts)}, "
                f"{wrong.count(False)} rejected; honest ones rejected: {honest.count(False)}",
                flush=True,
            )
            with inject_wrong_registrations(push_m=None):
                left_out = smooth_with_terrain_loops(
                    sim.sensor_data, sim.config, EstimatorOptions(), loops
                )
        table.extend(rows(seed, sim, run, injected, left_out))
    print(
        "\n| seed | closures | horizontal RMS (m) | final horizontal (m) | crossover height "
        "RMS (m) | crossings / determined | rounds | accepted / rejected | converged | "
        "run time (s) |"
    )
    print("| ---: | --- | ---: | ---: | ---: | --- | ---: | --- | --- | ---: |")
    print("\n".join(table))


if __name__ == "__main__":
    main()
