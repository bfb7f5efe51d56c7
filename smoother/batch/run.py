"""A whole batch run: discover, plan against the manifest, execute, summarise.

:func:`run_batch` is the library function behind ``hydronav batch``. It holds
an exclusive lock on the output folder (one run per folder at a time),
removes staging folders that a stopped run or a dead worker left behind
(before and after running), and writes
``summary.csv`` and ``index.html`` at the end, also when the run is
interrupted (KeyboardInterrupt propagates after that).

A mission whose configuration overrides do not merge into a valid
configuration, or whose files cannot be read, is not run: its folder gets
``error.txt`` and its summary row is ``failed`` with the one-line reason (it
gets no manifest record, so it is tried again next time).

Missions run largest first (total input size), which shortens the wall time
of archives whose missions differ in length. Tasks carry absolute paths, so a
Dask worker with another working folder finds the same files.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import re
import shutil
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Protocol

from smoother import __version__
from smoother.batch.discovery import MissionSource, discover_missions
from smoother.batch.executors import Executor
from smoother.batch.fingerprint import config_hash, fingerprint_files
from smoother.batch.job import (
    JobFunction,
    MissionOutcome,
    MissionTask,
    Status,
    run_mission,
    write_error_folder,
)
from smoother.batch.manifest import (
    MANIFEST_FILE,
    Manifest,
    MissionKey,
    MissionRecord,
    is_up_to_date,
)
from smoother.batch.overrides import merged_document
from smoother.batch.summary import INDEX_FILE, SUMMARY_FILE, SummaryRow, write_summary
from smoother.config.loader import config_from_dict, load_config
from smoother.config.model import Config
from smoother.config.writing import source_text
from smoother.errors import BagError, HydronavError, OutputError

LOCK_FILE = ".batch.lock"
RESERVED_NAMES = frozenset({MANIFEST_FILE, SUMMARY_FILE, INDEX_FILE})
_STAGING = re.compile(r"^\..+\.(partial|old)-[^/]+$")


class BatchProgress(Protocol):
    """Receives the plan once, then every outcome as it arrives."""

    def start(self, *, total: int, to_run: int, engine: str) -> None:
        """``total`` missions found, ``to_run`` of them not up to date, run on ``engine``."""

    def advance(self, outcome: MissionOutcome) -> None:
        """One mission finished (done or failed)."""


@dataclass(frozen=True)
class BatchResult:
    """Counts of a finished run; ``skipped`` missions were up to date."""

    total: int
    done: int
    failed: int
    skipped: int


@dataclass(frozen=True)
class _Ready:
    """A mission that can run: its result key and effective configuration."""

    mission: MissionSource
    key: MissionKey
    config: Config


@dataclass(frozen=True)
class _Unreadable:
    """A mission that cannot run: its overrides or files are broken."""

    mission: MissionSource
    error: HydronavError


def run_batch(
    roots: list[Path],
    config_path: Path,
    out_dir: Path,
    *,
    executor: Executor,
    estimator: str,
    force: bool = False,
    report: bool = True,
    job: JobFunction = run_mission,
    progress: BatchProgress | None = None,
) -> BatchResult:
    """Process every mission under ``roots`` that is not up to date into ``out_dir``.

    ``force`` ignores the manifest and redoes every mission; ``report`` writes each
    mission's ``report.html`` (linked from ``index.html``). ``job`` runs one
    mission (default :func:`~smoother.batch.job.run_mission`); it must be
    picklable for process pools and Dask.
    """
    base = load_config(config_path)
    template = source_text(base)
    missions = discover_missions(roots, exclude=(out_dir,))
    _check_names(missions)
    _prepare_output(out_dir)
    with _locked(out_dir):
        _remove_staging_leftovers(out_dir)
        manifest = Manifest.load(out_dir, fresh=force)
        plans = [_plan(m, base, config_path, estimator) for m in missions]
        ready = {p.mission.mission_id: p for p in plans if isinstance(p, _Ready)}
        unreadable = [p for p in plans if isinstance(p, _Unreadable)]
        tasks = [
            MissionTask(
                mission_id=p.mission.mission_id,
                paths=tuple(path.absolute() for path in p.mission.paths),
                config=p.config,
                estimator=estimator,
                output_dir=(out_dir / p.mission.folder_name).absolute(),
                report=report,
                config_template=template,
            )
            for p in sorted(ready.values(), key=_input_size, reverse=True)
            if force
            or not is_up_to_date(
                manifest.get(p.mission.mission_id), p.key, out_dir / p.mission.folder_name
            )
        ]
        finished: list[MissionOutcome] = []

        def record(outcome: MissionOutcome) -> None:
            plan = ready[outcome.mission_id]
            manifest.put(_record(plan, outcome))
            finished.append(outcome)
            if progress is not None:
                progress.advance(outcome)

        if progress is not None:
            progress.start(
                total=len(missions),
                to_run=len(tasks) + len(unreadable),
                engine=executor.description,
            )
        for broken in unreadable:
            write_error_folder(out_dir / broken.mission.folder_name, str(broken.error), None)
            if progress is not None:
                progress.advance(_unreadable_outcome(broken))
        try:
            if tasks:
                executor.run(job, tasks, record)
        finally:
            _remove_staging_leftovers(out_dir)
            rows = [_summary_row(p, manifest, out_dir) for p in plans]
            title = "hydronav batch: " + ", ".join(str(r) for r in roots)
            write_summary(out_dir, rows, title)
        done = sum(o.status is Status.DONE for o in finished)
        failed = len(unreadable) + sum(o.status is Status.FAILED for o in finished)
        return BatchResult(
            total=len(missions),
            done=done,
            failed=failed,
            skipped=len(ready) - len(tasks),
        )


def _check_names(missions: list[MissionSource]) -> None:
    for mission in missions:
        if mission.folder_name in RESERVED_NAMES:
            raise BagError(
                f"mission {mission.mission_id}: its output folder would be named like the "
                f"batch's own {mission.folder_name}: rename the bag"
            )


def _prepare_output(out_dir: Path) -> None:
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputError(f"{out_dir} exists and is not a folder: choose another -o")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"cannot create output folder {out_dir}: {err.strerror}") from err


@contextlib.contextmanager
def _locked(out_dir: Path) -> Iterator[None]:
    """Hold an exclusive advisory lock on ``out_dir/.batch.lock`` (released on exit)."""
    handle = (out_dir / LOCK_FILE).open("a+", encoding="utf-8")
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError as err:
            raise OutputError(
                f"{out_dir} is being written by another hydronav batch run: wait for it to "
                "finish or choose another -o"
            ) from err
        handle.seek(0)
        handle.truncate()
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        yield
    finally:
        handle.close()


def _remove_staging_leftovers(out_dir: Path) -> None:
    """Remove hidden staging folders of missions a stopped run did not finish."""
    for entry in out_dir.iterdir():
        if entry.is_dir() and _STAGING.match(entry.name):
            shutil.rmtree(entry, ignore_errors=True)


def _plan(
    mission: MissionSource, base: Config, config_path: Path, estimator: str
) -> _Ready | _Unreadable:
    try:
        document: dict[str, Any] = merged_document(dict(base.raw), mission.overrides)
        source = " + ".join(str(p) for p in (config_path, *mission.overrides))
        config = config_from_dict(
            document, source=source, path=None if mission.overrides else config_path
        )
        inputs = fingerprint_files(mission.files, mission.root)
    except HydronavError as err:
        return _Unreadable(mission=mission, error=err)
    key = MissionKey(
        inputs=inputs,
        config_hash=config_hash(document),
        estimator=estimator,
        hydronav_version=__version__,
    )
    return _Ready(mission=mission, key=key, config=config)


def _input_size(plan: _Ready) -> int:
    return sum(f.size for f in plan.key.inputs)


def _record(plan: _Ready, outcome: MissionOutcome) -> MissionRecord:
    return MissionRecord(
        mission_id=plan.mission.mission_id,
        folder=plan.mission.folder_name,
        key=plan.key,
        status=outcome.status,
        finished_utc=datetime.now(UTC).isoformat(timespec="seconds"),
        elapsed_s=outcome.elapsed_s,
        error=outcome.error,
        error_type=outcome.error_type,
        metrics=outcome.metrics,
        worker=outcome.worker,
    )


def _unreadable_outcome(plan: _Unreadable) -> MissionOutcome:
    return MissionOutcome(
        mission_id=plan.mission.mission_id,
        status=Status.FAILED,
        elapsed_s=None,
        error=str(plan.error),
        error_type=type(plan.error).__name__,
        metrics=None,
        worker="none",
    )


def _summary_row(plan: _Ready | _Unreadable, manifest: Manifest, out_dir: Path) -> SummaryRow:
    mission = plan.mission
    if isinstance(plan, _Unreadable):
        return SummaryRow(
            mission.mission_id, mission.folder_name, "failed", None, None, str(plan.error)
        )
    record = manifest.get(mission.mission_id)
    if record is None or not record.key.matches(plan.key):
        return SummaryRow(mission.mission_id, mission.folder_name, "pending", None, None, None)
    if record.status is Status.DONE and not is_up_to_date(
        record, plan.key, out_dir / mission.folder_name
    ):
        return SummaryRow(mission.mission_id, mission.folder_name, "pending", None, None, None)
    return SummaryRow(
        mission_id=mission.mission_id,
        folder=mission.folder_name,
        status=record.status.value,
        metrics=record.metrics,
        elapsed_s=record.elapsed_s,
        error=record.error,
    )
