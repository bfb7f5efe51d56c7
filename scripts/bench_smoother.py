"""Benchmark the factor-graph smoother on long simulated surveys (run by hand, not in tests).

For each ``--durations`` value the ``survey`` scenario is simulated once (in a
child process) and saved; the smoother then runs in a fresh process on one core
which reports its CPU and wall time per stage, milliseconds per keyframe, the
per-keyframe update time of the causal pass over the first and the last 10 % of
the mission (flat cost: their ratio stays near 1), and its peak resident memory
(``ru_maxrss``) next to that of a process that only loads the data.

    python scripts/bench_smoother.py --durations 3600 14400
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any


def _peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # kB on Linux


def simulate(duration_s: float, seed: int, path: Path) -> None:
    """Simulate the survey and pickle its sensor data and configuration to ``path``."""
    from smoother.simulate import run_scenario

    sim = run_scenario("survey", seed=seed, duration_s=duration_s)
    with path.open("wb") as handle:
        pickle.dump((sim.sensor_data, sim.config), handle)


def worker(data_path: Path, load_only: bool) -> dict[str, Any]:
    """Run the smoother on the saved mission and return the measurements."""
    from smoother.graph.run import run_isam2

    with data_path.open("rb") as handle:
        data, config = pickle.load(handle)
    result: dict[str, Any] = {"load_rss_mib": _peak_rss_mib()}
    if load_only:
        return result
    cpu, wall = time.process_time(), time.perf_counter()
    smoothed = run_isam2(data, config)
    result["cpu_s"] = time.process_time() - cpu
    result["wall_s"] = time.perf_counter() - wall
    summary = smoothed.summary
    result["keyframes"] = summary["keyframes"]
    result["stage_s"] = summary["stage_seconds"]
    result["update_ms"] = summary["update_ms"]
    result["batch_iterations"] = summary["batch"]["iterations"]
    result["peak_rss_mib"] = _peak_rss_mib()
    return result


def _run_child(args: list[str]) -> dict[str, Any]:
    out = subprocess.run(
        [sys.executable, __file__, *args], check=True, capture_output=True, text=True
    )
    parsed: dict[str, Any] = json.loads(out.stdout.strip().splitlines()[-1])
    return parsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--durations", type=float, nargs="+", default=[3600.0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--simulate", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--duration", type=float, help=argparse.SUPPRESS)
    parser.add_argument("--worker", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--load-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.simulate:
        simulate(args.duration, args.seed, args.simulate)
        print(json.dumps({"done": True}))
        return
    if args.worker:
        print(json.dumps(worker(args.worker, args.load_only)))
        return

    print(
        "| survey | keyframes | CPU (s) | wall (s) | ms/keyframe (CPU) | causal / full pass / "
        "marginals (s) | update ms first / last 10 % | peak RSS (MiB) | load-only RSS (MiB) |"
    )
    print("| --- | ---: | ---: | ---: | ---: | --- | --- | ---: | ---: |")
    for duration in args.durations:
        with tempfile.TemporaryDirectory() as folder:
            data_path = Path(folder) / "mission.pickle"
            started = time.perf_counter()
            _run_child(
                [
                    "--simulate",
                    str(data_path),
                    "--duration",
                    str(duration),
                    "--seed",
                    str(args.seed),
                ]
            )
            simulated_s = time.perf_counter() - started
            load = _run_child(["--worker", str(data_path), "--load-only"])
            run = _run_child(["--worker", str(data_path)])
        stages = run["stage_s"]
        update = run["update_ms"]
        print(
            f"| {duration / 3600:.2g} h | {run['keyframes']} | {run['cpu_s']:.1f} | "
            f"{run['wall_s']:.1f} | {1e3 * run['cpu_s'] / run['keyframes']:.2f} | "
            f"{stages['forward']:.1f} / {stages['batch']:.1f} / {stages.get('marginals', 0):.1f} | "
            f"{update['first_10_percent']:.2f} / {update['last_10_percent']:.2f} | "
            f"{run['peak_rss_mib']:.0f} | {load['load_rss_mib']:.0f} |",
            flush=True,
        )
        print(
            f"<!-- simulated in {simulated_s:.0f} s; batch iterations "
            f"{run['batch_iterations']}; load average {os.getloadavg()[0]:.1f} -->",
            flush=True,
        )


if __name__ == "__main__":
    main()
