"""``hydronav init`` against the shipped configurations: the smoother's accuracy with each.

    .venv/bin/python scripts/init_results.py --out init-results

For the sample mission (data/sample/lake-transect) and a simulated recording of
each packaged vehicle, writes the configuration ``init`` makes from the bag
alone (``--vehicle NAME``, and without a vehicle), checks that it loads, and
runs the smoother (``isam2``) with it and with the shipped configuration (the
one beside the bag). Prints a markdown table of the horizontal RMS and final
error against the truth beside the bag, and the verdict of each run.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "data" / "sample" / "lake-transect"


@dataclass(frozen=True)
class Mission:
    """A recording with the truth and the shipped configuration beside it."""

    label: str
    folder: Path
    vehicle: str


def _missions(out: Path, duration_s: float) -> list[Mission]:
    from smoother.config.loader import load_config
    from smoother.config.packaged import packaged_vehicle_names, packaged_vehicle_path
    from smoother.simulate.recording import write_mission

    missions = [Mission("sample mission (lake-transect)", SAMPLE, "falcon")]
    for name in packaged_vehicle_names():
        folder = out / f"sim-{name}"
        write_mission(
            folder,
            "survey",
            seed=3,
            duration_s=duration_s,
            config=load_config(packaged_vehicle_path(name)),
        )
        missions.append(Mission(f"{name}, survey {duration_s:g} s (seed 3)", folder, name))
    return missions


def _smoother(mission: Mission, config: Path, out: Path) -> dict[str, object]:
    from smoother.pipeline.runs import select_runs
    from smoother.report.compare import compare_mission
    from smoother.report.tables import metric_rows

    content = compare_mission(
        [mission.folder / "mission"], config, out, runs=select_runs(["isam2"])
    )
    return metric_rows(content)[0]


def main(argv: list[str] | None = None) -> int:
    """Command line entry point."""
    from smoother.bag.starter import starter_config
    from smoother.config.loader import load_config

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="work folder (must not exist)")
    parser.add_argument("--duration", type=float, default=300.0, help="simulated missions, s")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True)
    print("| mission | configuration | lines | horizontal RMS m | final m | verdict |")
    print("| --- | --- | --- | --- | --- | --- |")
    for k, mission in enumerate(_missions(args.out, args.duration)):
        configs = {"shipped (beside the bag)": mission.folder / "config.toml"}
        for vehicle in (mission.vehicle, None):
            starter = starter_config([mission.folder / "mission"], vehicle=vehicle)
            path = args.out / f"init-{k}-{vehicle or 'generic'}.toml"
            path.write_text(starter.text, encoding="utf-8")
            load_config(path)  # what check-config checks
            label = f"init --vehicle {vehicle}" if vehicle else "init (generic vehicle)"
            configs[label] = path
        for label, path in configs.items():
            row = _smoother(mission, path, args.out / f"run-{k}-{path.stem}")
            lines = len(path.read_text(encoding="utf-8").splitlines())
            print(
                f"| {mission.label} | {label} | {lines} | {row['rms_horizontal_m']:.2f} | "
                f"{row['final_horizontal_m']:.2f} | {row.get('verdict', 'ok')} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
