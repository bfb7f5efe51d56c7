"""The main job on the sample mission: compare every estimator against the truth, one report.

    python scripts/demo.py --out demo-out            # what `make demo` runs

Uses the sample mission in ``data/sample/lake-transect/`` (bag, config, truth).
When it is missing (a checkout without the data), the ``lake-transect``
scenario is simulated with seed 1 into ``OUT/simulated/`` first. The
comparison goes to ``OUT/compare/`` (``report.html``, ``metrics.json``,
``metrics.csv``, one folder per estimator). ``OUT`` is written atomically; an
earlier demo output in the same place is replaced, any other folder is left
alone (choose another ``--out``).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "data" / "sample" / "lake-transect"
SCENARIO, SEED = "lake-transect", 1
REPORT = Path("compare") / "report.html"


def _is_earlier_demo(out: Path) -> bool:
    return out.is_dir() and (out / REPORT).is_file()


def run_demo(out: Path, *, runs: list[str], jobs: int, quiet: bool) -> Path:
    """Compare the sample mission's estimators into ``out``; returns the report's path."""
    from smoother.output import atomic_output_dir
    from smoother.pipeline.runs import select_runs
    from smoother.progress import Progress
    from smoother.report.compare import compare_mission
    from smoother.simulate.recording import write_mission

    with (
        atomic_output_dir(out, overwrite=_is_earlier_demo(out)) as staging,
        Progress(enabled=not quiet) as progress,
    ):
        sample = SAMPLE
        if not (sample / "mission").is_dir() or not (sample / "config.toml").is_file():
            sample = staging / "simulated"
            progress.stage("simulate", total=None)
            write_mission(sample, SCENARIO, seed=SEED)
        compare_mission(
            [sample / "mission"],
            sample / "config.toml",
            staging / "compare",
            runs=select_runs(runs),
            progress=progress,
            command="python scripts/demo.py " + " ".join(sys.argv[1:]),
            jobs=jobs,
        )
    return out / REPORT


def main(argv: list[str] | None = None) -> int:
    """Command line entry point."""
    from smoother.errors import HydronavError

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("demo-out"), help="output folder")
    parser.add_argument(
        "--estimator",
        action="append",
        default=[],
        metavar="RUN",
        help="only this run of `hydronav compare` (repeatable; default: all)",
    )
    parser.add_argument(
        "-j",
        "--jobs",
        type=int,
        default=min(2, os.cpu_count() or 1),
        help="estimators run at once (default: 2 or the number of cores if fewer)",
    )
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress bars")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    try:
        report = run_demo(args.out, runs=args.estimator, jobs=max(1, args.jobs), quiet=args.quiet)
    except HydronavError as err:
        print(f"demo: error: {err}", file=sys.stderr)
        return 1
    print(f"report: {report}  ({time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
