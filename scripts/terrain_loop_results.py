"""Terrain loop closures on the simulated loop-survey (docs/results.md, "Terrain loop closures").

    PYTHONPATH=. python scripts/terrain_loop_results.py --seeds 1 2 3 [--duration 3600]

Simulates the survey (A50 message with beam ranges) per seed, runs the smoother once and
with terrain loop closures (the first smoothing of
:func:`smoother.pipeline.terrain_loops.smooth_with_terrain_loops` is the plain smoother's
run) and prints a Markdown table: the horizontal error against the truth (RMS over the
keyframes, final), the map's crossover height RMS, the rounds, the closures accepted and
rejected in the last round, and the run times (s).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from smoother.estimate import Estimate, EstimatorOptions
from smoother.pipeline.terrain_loops import TerrainLoopRun, smooth_with_terrain_loops
from smoother.simulate import DvlMessage, run_scenario
from smoother.simulate.mission import Simulation


def horizontal_errors(estimate: Estimate, sim: Simulation) -> tuple[float, float]:
    """RMS and final horizontal error (m) of ``estimate`` against the simulation's truth."""
    truth = sim.truth.at(estimate.t_ns).p_n
    error = np.linalg.norm(estimate.p_n[:, :2] - truth[:, :2], axis=1)
    return float(np.sqrt(np.mean(error**2))), float(error[-1])


def rows(seed: int, sim: Simulation, run: TerrainLoopRun) -> list[str]:
    """The table's two rows of one seed (without, with closures)."""
    summary = run.to_json()
    out = []
    for label, estimate, height, seconds in (
        ("without", run.first_estimate, summary["crossovers_before"], run.smooth_s),
        ("with", run.estimate, summary["crossovers_after"], run.total_s),
    ):
        rms, final = horizontal_errors(estimate, sim)
        loops = (
            f"{summary['rounds']} | {summary['accepted']} / {summary['rejected']} | "
            f"{'yes' if summary['converged'] else 'no'}"
            if label == "with"
            else "- | - | -"
        )
        out.append(
            f"| {seed} | {label} | {rms:.2f} | {final:.2f} | {height['height_rms_m']:.3f} | "
            f"{height['count']} / {height['determined']} | {loops} | {seconds:.0f} |"
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--duration", type=float, default=None, help="s (default: the scenario's)")
    parser.add_argument("--scenario", default="loop-survey")
    args = parser.parse_args()
    table = []
    for seed in args.seeds:
        started = time.perf_counter()
        sim = run_scenario(
            args.scenario, seed=seed, duration_s=args.duration, dvl_message=DvlMessage.A50
        )
        simulated = time.perf_counter() - started
        run = smooth_with_terrain_loops(sim.sensor_data, sim.config, EstimatorOptions())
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
        table.extend(rows(seed, sim, run))
    print(
        "\n| seed | closures | horizontal RMS (m) | final horizontal (m) | crossover height "
        "RMS (m) | crossings / determined | rounds | accepted / rejected | converged | "
        "run time (s) |"
    )
    print("| ---: | --- | ---: | ---: | ---: | --- | ---: | --- | --- | ---: |")
    print("\n".join(table))


if __name__ == "__main__":
    main()
