"""Find the missions of a bag archive.

Rules (docs/batch.md gives them with examples):

- A folder holding ``metadata.yaml`` and at least one storage file (``*.db3``,
  ``*.mcap``, optionally ``.zstd``-compressed) is one ROS 2 mission, however many
  storage files it has; nothing below it is searched.
- Every other ``*.bag`` file is a ROS 1 mission, except split bags: files
  ``NAME_0.bag, NAME_1.bag, ..., NAME_k.bag`` in one folder whose indices run
  without a gap from 0 are the parts of one mission ``NAME`` (read as one
  time-ordered stream, parts in index order). Numbered files that do not start
  at 0 or have a gap (``dive_1.bag, dive_3.bag``), or that sit beside a
  ``NAME.bag``, stay separate missions.
- Hidden files and folders (name starting with ``.``) and the excluded folders
  (the batch output) are skipped.
- The mission id is the mission's path relative to the archive folder given on
  the command line, POSIX separators, without ``.bag`` or the split index, e.g.
  ``2024/dive3``. It is stable as long as that folder is given; ids must be
  unique over all given folders.
- Configuration overrides (partial TOML, deep-merged over ``--config``, later
  files win): ``hydronav.toml`` in every folder from the archive folder down to
  the mission's folder (a ROS 2 mission's own folder included), then
  ``<mission name>.hydronav.toml`` beside the bag (or beside the ROS 2 folder).
"""

from __future__ import annotations

import os
import re
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

from smoother.errors import BagError

FOLDER_OVERRIDE_NAME = "hydronav.toml"
MISSION_OVERRIDE_SUFFIX = ".hydronav.toml"
ROS2_METADATA = "metadata.yaml"
ROS2_STORAGE_SUFFIXES = (".db3", ".mcap", ".db3.zstd", ".mcap.zstd")
ROS1_SUFFIX = ".bag"
_SPLIT_STEM = re.compile(r"^(?P<base>.+)_(?P<index>\d+)$")


@dataclass(frozen=True)
class MissionSource:
    """One mission of an archive.

    ``paths`` is what the bag reader opens (ROS 1 parts in order, or the one
    ROS 2 folder); ``files`` every file whose content makes the mission (for the
    input fingerprint); ``overrides`` the configuration overrides, general first;
    ``root`` the archive folder the id is relative to.
    """

    mission_id: str
    root: Path
    paths: tuple[Path, ...]
    files: tuple[Path, ...]
    overrides: tuple[Path, ...]

    @property
    def folder_name(self) -> str:
        """Name of the mission's output folder: the id with ``/`` written as ``__``."""
        return self.mission_id.replace("/", "__")


def discover_missions(
    roots: list[Path] | tuple[Path, ...], *, exclude: tuple[Path, ...] = ()
) -> list[MissionSource]:
    """Every mission under ``roots``, sorted by id; raises BagError if there is none."""
    excluded = {p.resolve() for p in exclude}
    missions: list[MissionSource] = []
    for root in roots:
        if not root.is_dir():
            raise BagError(
                f"{root}: not a folder: give the archive folders that hold the bags "
                "(ROS 1 *.bag files or ROS 2 bag folders)"
            )
        missions.extend(_walk(root, root, (), excluded, set()))
    if not missions:
        names = ", ".join(str(r) for r in roots)
        raise BagError(
            f"no missions found under {names}: expected ROS 1 *.bag files or ROS 2 bag "
            f"folders ({ROS2_METADATA} with *.db3 or *.mcap files)"
        )
    _check_unique(missions)
    return sorted(missions, key=lambda m: m.mission_id)


def _check_unique(missions: list[MissionSource]) -> None:
    by_folder: dict[str, MissionSource] = {}
    for mission in missions:
        other = by_folder.get(mission.folder_name)
        if other is not None:
            raise BagError(
                f"missions {other.root / other.mission_id} and {mission.root / mission.mission_id} "
                f"both get the id {mission.folder_name!r}: give their common parent folder "
                "instead of both folders, or rename one"
            )
        by_folder[mission.folder_name] = mission


def _is_ros2_folder(entries: list[os.DirEntry[str]]) -> bool:
    names = {e.name for e in entries if e.is_file()}
    return ROS2_METADATA in names and any(n.endswith(ROS2_STORAGE_SUFFIXES) for n in names)


def _scan(folder: Path) -> list[os.DirEntry[str]]:
    try:
        with os.scandir(folder) as it:
            return sorted((e for e in it if not e.name.startswith(".")), key=lambda e: e.name)
    except OSError as err:
        raise BagError(f"{folder}: cannot list the folder: {err.strerror}") from err


def _walk(
    root: Path,
    folder: Path,
    inherited: tuple[Path, ...],
    excluded: set[Path],
    visited: set[Path],
) -> list[MissionSource]:
    real = folder.resolve()
    if real in excluded or real in visited:
        return []
    visited.add(real)
    entries = _scan(folder)
    overrides = inherited + tuple(
        Path(e.path) for e in entries if e.name == FOLDER_OVERRIDE_NAME and e.is_file()
    )
    if _is_ros2_folder(entries):
        return [_ros2_mission(root, folder, entries, overrides)]
    missions = _ros1_missions(root, folder, entries, overrides)
    for entry in entries:
        if entry.is_dir():
            missions.extend(_walk(root, Path(entry.path), overrides, excluded, visited))
    return missions


def _mission_id(root: Path, location: Path) -> str:
    relative = location.relative_to(root)
    return relative.as_posix() if relative.parts else root.resolve().name


def _named_override(folder: Path, name: str) -> tuple[Path, ...]:
    path = folder / f"{name}{MISSION_OVERRIDE_SUFFIX}"
    return (path,) if path.is_file() else ()


def _ros2_mission(
    root: Path, folder: Path, entries: list[os.DirEntry[str]], overrides: tuple[Path, ...]
) -> MissionSource:
    files = tuple(
        Path(e.path)
        for e in entries
        if e.is_file() and (e.name == ROS2_METADATA or e.name.endswith(ROS2_STORAGE_SUFFIXES))
    )
    return MissionSource(
        mission_id=_mission_id(root, folder),
        root=root,
        paths=(folder,),
        files=files,
        overrides=overrides + _named_override(folder.parent, folder.name),
    )


def _ros1_missions(
    root: Path, folder: Path, entries: list[os.DirEntry[str]], overrides: tuple[Path, ...]
) -> list[MissionSource]:
    bags = [Path(e.path) for e in entries if e.is_file() and e.name.endswith(ROS1_SUFFIX)]
    stems = {b.name[: -len(ROS1_SUFFIX)] for b in bags}
    parts: dict[str, dict[int, Path]] = defaultdict(dict)
    singles: list[Path] = []
    for bag in bags:
        match = _SPLIT_STEM.match(bag.name[: -len(ROS1_SUFFIX)])
        if match is None or match["base"] in stems:
            singles.append(bag)
        else:
            parts[match["base"]][int(match["index"])] = bag
    groups: list[tuple[str, tuple[Path, ...]]] = [
        (b.name[: -len(ROS1_SUFFIX)], (b,)) for b in singles
    ]
    for base, indexed in parts.items():
        if sorted(indexed) == list(range(len(indexed))):
            groups.append((base, tuple(indexed[i] for i in sorted(indexed))))
        else:
            groups.extend((p.name[: -len(ROS1_SUFFIX)], (p,)) for p in indexed.values())
    return [
        MissionSource(
            mission_id=_mission_id(root, folder / name),
            root=root,
            paths=files,
            files=files,
            overrides=overrides + _named_override(folder, name),
        )
        for name, files in groups
    ]
