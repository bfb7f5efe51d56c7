"""Batch benchmarks: speed-up of the process pool, and the cost of input fingerprints.

Speed-up: simulates ``--missions`` lake-transect missions (``--duration`` s each,
ROS 1 bags, seeds 1..N) into a temporary archive, then runs ``hydronav batch``'s
library function on one worker and on two (fresh output folders, so every
mission runs), and prints the wall times and their ratio. ``--dask`` adds a run
on a two-process Dask LocalCluster, whose trajectories must equal the pool's
byte for byte.

Fingerprints: hashes a ``--hash-mib`` MiB file whole and by its first and last
MiB (warm page cache: the CPU cost; a cold read adds the disk's throughput).

Each run prints its wall time, the CPU time of its worker processes and the
1-minute load average before and after: on a shared machine, a load above the
core count means the workers did not have the cores to themselves. Before each
pair of runs a control times fixed pure-Python work on one and two processes:
the speed-up the machine offered at that moment.

    python scripts/bench_batch.py --missions 8 --duration 120 --repeat 2 --dask
"""

from __future__ import annotations

import argparse
import hashlib
import os
import resource
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

from smoother.batch.executors import DaskExecutor, Executor, LocalPoolExecutor
from smoother.batch.fingerprint import EDGE_BYTES, edge_digest
from smoother.batch.run import run_batch
from smoother.pipeline.registry import DEFAULT_ESTIMATOR
from smoother.simulate.bagwriter import BagFormat
from smoother.simulate.recording import write_mission


def _full_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        while block := handle.read(8 * EDGE_BYTES):
            digest.update(block)
    return digest.hexdigest()


def bench_fingerprint(folder: Path, size_mib: int) -> None:
    """Print the time of a full SHA-256 and of the first/last-MiB digest of one file."""
    path = folder / "big.bag"
    with path.open("wb") as handle:
        for _ in range(size_mib):
            handle.write(os.urandom(EDGE_BYTES))
    size = path.stat().st_size
    _full_sha256(path)  # warm the page cache
    start = time.perf_counter()
    _full_sha256(path)
    full_s = time.perf_counter() - start
    start = time.perf_counter()
    repeats = 100
    for _ in range(repeats):
        edge_digest(path, size)
    edge_s = (time.perf_counter() - start) / repeats
    print(
        f"fingerprint of a {size_mib} MiB file (warm cache): full SHA-256 {full_s:.3f} s "
        f"({size_mib / full_s:.0f} MiB/s), first+last MiB {edge_s * 1e3:.2f} ms"
    )
    path.unlink()


def _spin(n: int) -> float:
    """Fixed pure-Python work; returns its CPU time."""
    started = time.process_time()
    total = 0
    for i in range(n):
        total += i * i
    return time.process_time() - started


def bench_capacity() -> None:
    """Print how much faster fixed CPU work runs on two processes than on one right now.

    The control for the speed-up below: on a shared machine it shows how many
    cores were free, whatever the batch code does.
    """
    walls = {}
    for workers in (1, 2):
        start = time.perf_counter()
        with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
            list(pool.map(_spin, [20_000_000] * 4))
        walls[workers] = time.perf_counter() - start
    print(
        f"control, fixed CPU work in 4 parts: 1 process {walls[1]:.1f} s, "
        f"2 processes {walls[2]:.1f} s: {walls[1] / walls[2]:.2f}x"
    )


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _run(archive: Path, config: Path, out: Path, executor: Executor, estimator: str) -> float:
    """Wall time of one batch run; prints it with the workers' CPU time and the load."""
    load_before = os.getloadavg()[0]
    cpu_before = _children_cpu_s()
    start = time.perf_counter()
    result = run_batch([archive], config, out, executor=executor, estimator=estimator)
    wall = time.perf_counter() - start
    if result.failed:
        raise SystemExit(f"{result.failed} missions failed: see {out / 'summary.csv'}")
    print(
        f"{executor.description}: {result.done} missions in {wall:.1f} s wall, "
        f"{_children_cpu_s() - cpu_before:.1f} s worker CPU, "
        f"1-min load average {load_before:.1f} -> {os.getloadavg()[0]:.1f}"
    )
    return wall


def _same_trajectories(a: Path, b: Path) -> bool:
    files_a = sorted(p.relative_to(a) for p in a.glob("*/trajectory.tum"))
    files_b = sorted(p.relative_to(b) for p in b.glob("*/trajectory.tum"))
    return files_a == files_b and all((a / f).read_bytes() == (b / f).read_bytes() for f in files_a)


def bench_speedup(
    folder: Path, missions: int, duration_s: float, estimator: str, *, dask: bool, repeat: int
) -> None:
    """Print the wall time of ``missions`` missions on one and on two pool workers.

    The two are run alternately ``repeat`` times; the speed-up is that of the
    fastest run of each (the least disturbed by other load).
    """
    archive = folder / "archive"
    start = time.perf_counter()
    for seed in range(1, missions + 1):
        write_mission(
            archive / f"mission-{seed:02d}",
            "lake-transect",
            seed=seed,
            duration_s=duration_s,
            bag_format=BagFormat.ROS1,
        )
    print(
        f"simulated {missions} x {duration_s:g} s missions in {time.perf_counter() - start:.1f} s"
    )
    config = archive / "mission-01" / "config.toml"
    one, two = [], []
    for run in range(repeat):
        bench_capacity()
        one.append(_run(archive, config, folder / f"out-1-{run}", LocalPoolExecutor(1), estimator))
        two.append(_run(archive, config, folder / f"out-2-{run}", LocalPoolExecutor(2), estimator))
    print(
        f"speed-up two workers / one (fastest of {repeat} each: {min(one):.1f} s, "
        f"{min(two):.1f} s): {min(one) / min(two):.2f}x"
    )
    if dask:
        _run(archive, config, folder / "out-dask", DaskExecutor(address=None, workers=2), estimator)
        same = _same_trajectories(folder / "out-2-0", folder / "out-dask")
        print(f"Dask trajectories byte-identical to the pool's: {same}")


def main() -> None:
    """Parse the options and run both benchmarks."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--missions", type=int, default=8)
    parser.add_argument("--duration", type=float, default=120.0, help="seconds per mission")
    parser.add_argument("--estimator", default=DEFAULT_ESTIMATOR)
    parser.add_argument("--dask", action="store_true", help="also run on a Dask LocalCluster")
    parser.add_argument("--hash-mib", type=int, default=1024)
    parser.add_argument("--repeat", type=int, default=1, help="alternate runs per engine size")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-batch-") as tmp:
        folder = Path(tmp)
        bench_fingerprint(folder, args.hash_mib)
        bench_speedup(
            folder,
            args.missions,
            args.duration,
            args.estimator,
            dask=args.dask,
            repeat=args.repeat,
        )


if __name__ == "__main__":
    main()
