"""Time and peak memory of ``hydronav simulate`` (the library call behind it), by hand.

Each duration runs in its own child process so that its peak resident memory
(``resource.getrusage(RUSAGE_SELF).ru_maxrss``) is its own; a flat peak over
durations shows that the recording is streamed::

    /tmp/venv/bin/python scripts/bench_simulate.py --scenario survey --durations 900 3600

Prints one JSON line per run and a table.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _child(scenario: str, duration_s: float, bag_format: str, seed: int) -> None:
    from smoother.simulate import BagFormat
    from smoother.simulate.recording import write_mission

    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        summary = write_mission(
            Path(tmp) / "out",
            scenario,
            seed=seed,
            duration_s=duration_s,
            bag_format=BagFormat(bag_format),
        )
        elapsed = time.perf_counter() - start
        files = [p for p in summary.folder.rglob("*") if p.is_file()]
        size = sum(p.stat().st_size for p in files)
        bag_size = sum(p.stat().st_size for p in files if summary.bag in (p, *p.parents))
    usage = resource.getrusage(resource.RUSAGE_SELF)
    peak_mib = usage.ru_maxrss / 1024.0
    print(
        json.dumps(
            {
                "scenario": scenario,
                "duration_s": duration_s,
                "format": bag_format,
                "seconds": round(elapsed, 2),
                "cpu_seconds": round(usage.ru_utime + usage.ru_stime, 2),
                "real_time_factor": round(duration_s / elapsed, 1),
                "peak_rss_mib": round(peak_mib, 1),
                "messages": sum(summary.message_counts.values()),
                "bag_mib": round(bag_size / 2**20, 1),
                "output_mib": round(size / 2**20, 1),
            }
        )
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="survey")
    parser.add_argument("--durations", type=float, nargs="+", default=[900.0, 3600.0])
    parser.add_argument("--format", default="ros2-mcap", dest="bag_format")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        _child(args.scenario, args.durations[0], args.bag_format, args.seed)
        return
    rows = []
    for duration in args.durations:
        command = [
            sys.executable,
            __file__,
            "--child",
            "--scenario",
            args.scenario,
            "--durations",
            str(duration),
            "--format",
            args.bag_format,
            "--seed",
            str(args.seed),
        ]
        output = subprocess.run(command, check=True, capture_output=True, text=True).stdout
        row = json.loads(output.strip().splitlines()[-1])
        print(json.dumps(row), flush=True)
        rows.append(row)
    print(
        "\n| duration (s) | wall (s) | CPU (s) | x real time | peak RSS (MiB) | messages "
        "| bag (MiB) |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(
            f"| {r['duration_s']:g} | {r['seconds']} | {r['cpu_seconds']} | "
            f"{r['real_time_factor']} | {r['peak_rss_mib']} | {r['messages']} | {r['bag_mib']} |"
        )


if __name__ == "__main__":
    main()
