"""The missions the byte-mutation fuzzing damages: simulated, one per bag format."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from smoother.simulate.bagwriter import BagFormat
from smoother.simulate.recording import write_mission

#: The formats, by the short name tables use.
FORMATS: dict[str, BagFormat] = {
    "ros1": BagFormat.ROS1,
    "sqlite3": BagFormat.ROS2_SQLITE3,
    "mcap": BagFormat.ROS2_MCAP,
}


@dataclass(frozen=True)
class FuzzMission:
    """A simulated mission's bag and configuration."""

    fmt: str
    bag: Path
    config: Path


def simulated_missions(folder: Path, *, duration_s: float, seed: int = 1) -> list[FuzzMission]:
    """One lake-transect mission of ``duration_s`` per format, written under ``folder``."""
    missions = []
    for name, bag_format in FORMATS.items():
        summary = write_mission(
            folder / name, "lake-transect", seed=seed, duration_s=duration_s, bag_format=bag_format
        )
        missions.append(FuzzMission(name, summary.bag, summary.folder / "config.toml"))
    return missions


def command_args(
    mission: FuzzMission, bag: Path, command: str, output: Path
) -> tuple[list[str], Path | None]:
    """The command line of ``command`` (``inspect`` or an estimator name) over ``bag``."""
    if command == "inspect":
        return ["inspect", str(bag), "--config", str(mission.config), "--json"], None
    args = ["reconstruct", str(bag), "--config", str(mission.config), "--estimator", command]
    return [*args, "--no-report", "-q", "-o", str(output)], output


def mutant_path(folder: Path, mission: FuzzMission, index: int) -> Path:
    """Where mutant ``index`` of ``mission`` is written."""
    return folder / (f"m{index}.bag" if mission.fmt == "ros1" else f"m{index}")
