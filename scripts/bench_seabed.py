"""Cost of the seabed map against the smoother's run time (docs/benchmarks.md, "Seabed map").

    PYTHONPATH=. python scripts/bench_seabed.py --duration 3600

Simulates the seabed-survey scenario stretched to ``--duration`` seconds (the block
surveyed again and again) with the A50 message, runs the smoother (isam2, default
options), then maps its estimate: points, grid, crossovers and the DVL's tilt from them
(:func:`build_map`, its default: a significant tilt applied and the crossings checked again)
and the files (:func:`write_map`: PLY point clouds, the Poisson mesh, the grid). Prints the
CPU and wall times of each and the map's share of the smoother's time.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from smoother.estimate import EstimatorOptions
from smoother.mapping.seabed_map import build_map, write_map
from smoother.pipeline.registry import run_estimator
from smoother.simulate import DvlMessage, run_scenario


def _timed(label: str, work):  # type: ignore[no-untyped-def]
    wall, cpu = time.perf_counter(), time.process_time()
    result = work()
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    print(f"{label}: wall {wall:.2f} s, CPU {cpu:.2f} s", flush=True)
    return result, wall, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3600.0)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    sim, _, _ = _timed(
        "simulate",
        lambda: run_scenario(
            "seabed-survey", seed=args.seed, duration_s=args.duration, dvl_message=DvlMessage.A50
        ),
    )
    estimate, smoother_wall, smoother_cpu = _timed(
        "smoother (isam2)",
        lambda: run_estimator(sim.sensor_data, sim.config, "isam2", EstimatorOptions()),
    )
    seabed, build_wall, build_cpu = _timed(
        "map: points, grid, crossovers", lambda: build_map(estimate, sim.sensor_data, sim.config)
    )
    with tempfile.TemporaryDirectory() as folder:
        entry, files_wall, files_cpu = _timed(
            "map: files (PLY, mesh, grid)", lambda: write_map(Path(folder), seabed, sim.config)
        )
    print(
        f"points {len(seabed.points)}, crossings {len(seabed.crossings)} "
        f"({len(seabed.determined)} determined), mesh {entry['mesh']}, stages "
        f"{ {k: round(v, 2) for k, v in entry['stage_seconds'].items()} }"
    )
    total_cpu = build_cpu + files_cpu
    print(
        f"map CPU {total_cpu:.2f} s = {100 * total_cpu / smoother_cpu:.1f} % of the smoother's "
        f"{smoother_cpu:.1f} s CPU (wall {build_wall + files_wall:.2f} s against "
        f"{smoother_wall:.1f} s)"
    )


if __name__ == "__main__":
    main()
