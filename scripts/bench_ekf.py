"""Benchmark the EKF baselines on a long simulated survey (run by hand, not in tests).

Simulates the ``survey`` scenario for ``--duration`` seconds (default one hour)
and saves it once; each estimator then runs in a fresh single-threaded process
(``OPENBLAS_NUM_THREADS=1``),
which reports its CPU time, microseconds per filter epoch, the real-time factor
and the memory the estimator added: the peak resident set during the run (Linux
``VmHWM``, reset after loading the data) minus the resident set before it. For
the RTS smoothers the table also gives what storing every epoch's covariances and
Jacobians would take instead of the checkpoints. Before the timed runs every
estimator runs once on 5 s of the survey, so that numba's cache holds the compiled
kernels (their compilation, or loading, is reported on its own); ``--repeat N``
runs each estimator in N fresh processes and keeps the fastest.

    python scripts/bench_ekf.py --duration 3600 --repeat 2
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ESTIMATORS = ("ekf-kinematic", "rts-kinematic", "ekf-hydro", "rts-hydro")


def _status_mb(field: str) -> float:
    """A ``/proc/self/status`` memory field (kB) in MB."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return float(line.split()[1]) / 1024.0
    raise RuntimeError(f"/proc/self/status has no {field}")


def worker(name: str, data_path: Path) -> None:
    """Run one estimator on the saved mission and print a JSON line of measurements."""
    from smoother.ekf.estimators import run_ekf
    from smoother.ekf.settings import EkfSettings, FilterKind

    with data_path.open("rb") as handle:
        data, config = pickle.load(handle)
    gc.collect()
    before = _status_mb("VmRSS")
    Path("/proc/self/clear_refs").write_text("5")  # reset the peak (VmHWM) to the current RSS
    kind = FilterKind.KINEMATIC if name.endswith("kinematic") else FilterKind.HYDRODYNAMIC
    settings = EkfSettings(kind=kind, smooth=name.startswith("rts"))
    cpu = time.process_time()
    estimate = run_ekf(data, config, settings)
    result = {
        "estimator": name,
        "cpu_s": time.process_time() - cpu,
        "epochs": int(estimate.summary["epochs"]),
        "n": 16 if kind is FilterKind.KINEMATIC else 19,
        "rss_before_mb": before,
        "added_mb": _status_mb("VmHWM") - before,
    }
    print(json.dumps(result))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3600.0, help="survey length, s")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--repeat", type=int, default=1, help="processes per estimator (best)")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    parser.add_argument("--data", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.worker, args.data)
        return

    from smoother.ekf.estimators import run_ekf
    from smoother.ekf.settings import EkfSettings, FilterKind
    from smoother.simulate import run_scenario

    short = run_scenario("survey", seed=args.seed, duration_s=5.0)
    started = time.perf_counter()
    for kind in FilterKind:
        for smooth in (False, True):
            run_ekf(short.sensor_data, short.config, EkfSettings(kind=kind, smooth=smooth))
    warm_up_s = time.perf_counter() - started
    print(f"kernels compiled or loaded from the cache, and a 5 s run: {warm_up_s:.1f} s")
    started = time.perf_counter()
    sim = run_scenario("survey", seed=args.seed, duration_s=args.duration)
    print(f"survey of {args.duration:.0f} s simulated in {time.perf_counter() - started:.0f} s")
    with tempfile.TemporaryDirectory() as folder:
        data_path = Path(folder) / "mission.pickle"
        with data_path.open("wb") as handle:
            pickle.dump((sim.sensor_data, sim.config), handle)
        del sim
        rows = []
        for name in ESTIMATORS:
            runs = [
                json.loads(
                    subprocess.run(
                        [sys.executable, __file__, "--worker", name, "--data", str(data_path)],
                        check=True,
                        capture_output=True,
                        text=True,
                        env={**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"},
                    )
                    .stdout.strip()
                    .splitlines()[-1]
                )
                for _ in range(args.repeat)
            ]
            rows.append(min(runs, key=lambda run: float(run["cpu_s"])))
    print(f"\nresident set after loading the data: {rows[0]['rss_before_mb']:.0f} MB\n")
    print(
        "| estimator | epochs | CPU time [s] | per epoch [us] | real-time factor | "
        "memory added [MB] | every epoch stored [MB] |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for row in rows:
        epochs, cpu, n = int(row["epochs"]), float(row["cpu_s"]), int(row["n"])
        stored = (
            f"{epochs * (3 * n * n + 2 * n) * 8 / 1e6:.0f}"
            if str(row["estimator"]).startswith("rts")
            else "-"
        )
        print(
            f"| {row['estimator']} | {epochs} | {cpu:.1f} | {cpu / epochs * 1e6:.0f} | "
            f"{args.duration / cpu:.0f}x | {float(row['added_mb']):.0f} | {stored} |"
        )


if __name__ == "__main__":
    main()
