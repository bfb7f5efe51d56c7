"""Byte-mutation fuzzing of hydronav's bag input, and the bad-input corpus, run by hand.

    .venv/bin/python scripts/fuzz_bags.py --mutants 2000            # per format and command
    .venv/bin/python scripts/fuzz_bags.py --corpus                  # the corpus table

Simulates one lake-transect mission of ``--duration`` s per bag format (ROS 1,
ROS 2 sqlite3, ROS 2 mcap), writes ``--mutants`` seeded mutants of each
(tests/fuzz/kit.py: flipped bytes, spans overwritten with random bytes or
0xff, truncation, duplicated chunks), runs every ``--commands`` entry
(``inspect`` or an estimator name) over each in-process under a time bound
proportional to the bag's size, and prints a Markdown table of the outcomes
per format and command: ``ok`` (exit 0, finite results, repairs reported),
``error`` (exit 1, one line), ``failure`` (a traceback, a hang, anything
else), with every failure listed below it. Exits 1 when anything failed.
``--corpus`` prints the corpus table of docs/robustness.md instead.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the tests package

from tests.fuzz.corpus import CASES
from tests.fuzz.kit import (
    SECONDS_FLOOR,
    Outcome,
    Status,
    bound_for,
    data_file,
    mutations,
    run_cli,
    verdict,
    write_mutant,
)
from tests.fuzz.missions import (
    FuzzMission,
    command_args,
    mutant_path,
    simulated_missions,
)


def fuzz(
    mission: FuzzMission, command: str, count: int, seed: int, folder: Path
) -> list[tuple[str, Outcome]]:
    """``count`` mutants of ``mission`` through ``command``: (mutation label, outcome)."""
    results = []
    size = data_file(mission.bag).stat().st_size
    for index, mutation in enumerate(mutations(size, count, seed)):
        bag = write_mutant(mission.bag, mutation, mutant_path(folder, mission, index))
        args, output = command_args(mission, bag, command, folder / f"out{index}")
        outcome = verdict(run_cli(args, bound_s=bound_for(bag)), output=output)
        results.append((mutation.label(), outcome))
        for path in (bag, output):
            if path is not None and path.is_dir():
                shutil.rmtree(path)
            elif path is not None and path.exists():
                path.unlink()
    return results


def mutant_table(
    missions: Sequence[FuzzMission], commands: Sequence[str], count: int, seed: int, work: Path
) -> bool:
    """Print the per-format, per-command table; True when nothing failed."""
    print("| format | command | mutants | ok | error | failure | slowest (s) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    failures: list[str] = []
    for mission in missions:
        for command in commands:
            folder = Path(tempfile.mkdtemp(dir=work))
            results = fuzz(mission, command, count, seed, folder)
            counts = {s: sum(o.status is s for _, o in results) for s in Status}
            slowest = max(o.seconds for _, o in results)
            print(
                f"| {mission.fmt} | {command} | {len(results)} | {counts[Status.OK]} | "
                f"{counts[Status.ERROR]} | {counts[Status.FAILURE]} | {slowest:.1f} |",
                flush=True,
            )
            failures += [
                f"{mission.fmt} {command} {label}: {o.detail}"
                for label, o in results
                if o.status is Status.FAILURE
            ]
    for line in failures:
        print(f"- {line}")
    return not failures


def corpus_table(work: Path) -> bool:
    """Print the corpus table; True when every case ended as expected."""
    print("| case | input | expected | outcome |")
    print("| --- | --- | --- | --- |")
    good = True
    for case in CASES:
        folder = work / case.name
        folder.mkdir()
        prepared = case.build(folder)
        run = run_cli(prepared.args, bound_s=SECONDS_FLOOR)
        outcome = verdict(run, output=prepared.output)
        shown = outcome.detail if outcome.status is Status.ERROR else run.stderr.strip()
        said = outcome.detail if outcome.status is Status.ERROR else run.stdout + run.stderr
        matched = outcome.status is case.expect and case.contains in said.replace(str(folder), "")
        good &= matched
        text = shown.replace(str(folder), "…").replace("|", "\\|")
        mark = "" if matched else " **unexpected**"
        print(f"| {case.name} | {case.what} | {case.expect.value} | {text or 'exit 0'}{mark} |")
    return good


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mutants", type=int, default=200, help="mutants per format/command")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--duration", type=float, default=60.0, help="mission length, s")
    parser.add_argument(
        "--commands", default="inspect,ekf-kinematic", help="inspect and/or estimator names"
    )
    parser.add_argument("--corpus", action="store_true", help="print the corpus table instead")
    parser.add_argument("--workdir", type=Path, default=None, help="scratch folder")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(dir=args.workdir) as scratch:
        work = Path(scratch)
        if args.corpus:
            good = corpus_table(work)
        else:
            missions = simulated_missions(work / "missions", duration_s=args.duration)
            commands = [c.strip() for c in args.commands.split(",") if c.strip()]
            good = mutant_table(missions, commands, args.mutants, args.seed, work)
    print(f"\n{time.perf_counter() - started:.0f} s")
    return 0 if good else 1


if __name__ == "__main__":
    sys.exit(main())
