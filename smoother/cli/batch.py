"""``hydronav batch``: reconstruct every mission of one or more bag archives."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from types import TracebackType

import click
from rich.console import Console
from rich.markup import escape
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from smoother.batch.executors import DaskExecutor, Executor, LocalPoolExecutor
from smoother.batch.job import MissionOutcome, Status
from smoother.batch.run import run_batch
from smoother.batch.summary import SUMMARY_FILE
from smoother.cli.options import verbose_option
from smoother.progress import configure_logging

EXIT_INTERRUPTED = 130


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity where the OS has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


class RichBatchProgress:
    """One aggregate bar on stderr: missions finished (up to date ones included) / found,
    and the failures so far."""

    def __init__(self, *, quiet: bool) -> None:
        self._console = Console(stderr=True, quiet=quiet)
        self._progress = Progress(
            TextColumn("[bold]missions"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[failures]} failed"),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            console=self._console,
        )
        self._task: TaskID | None = None
        self._failures = 0

    @property
    def console(self) -> Console:
        """The console the bar draws on (log lines print above it)."""
        return self._console

    def __enter__(self) -> RichBatchProgress:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._task is not None:
            self._progress.stop()

    def start(self, *, total: int, to_run: int, engine: str) -> None:
        """See :class:`smoother.batch.run.BatchProgress`."""
        self._console.print(
            f"{_missions(total)}: {total - to_run} up to date, {to_run} to run on {engine}"
        )
        self._task = self._progress.add_task(
            "missions", total=total, completed=total - to_run, failures=0
        )
        self._progress.start()

    def advance(self, outcome: MissionOutcome) -> None:
        """See :class:`smoother.batch.run.BatchProgress`."""
        if outcome.status is Status.FAILED:
            self._failures += 1
            self._progress.console.print(
                f"[red]failed[/] {escape(outcome.mission_id)}: {escape(outcome.error or '')}"
            )
        if self._task is not None:
            self._progress.update(self._task, advance=1, failures=self._failures)


def _missions(count: int) -> str:
    return f"{count} mission{'' if count == 1 else 's'}"


def _executor(workers: int | None, dask_local: bool, scheduler: str | None) -> Executor:
    if dask_local and scheduler is not None:
        raise click.UsageError("give either --dask-local or --scheduler, not both")
    if scheduler is not None:
        if workers is not None:
            raise click.UsageError(
                "--workers does not apply to --scheduler: the cluster has its own"
            )
        return DaskExecutor(address=scheduler, workers=0)
    count = available_cores() if workers is None else workers
    if dask_local:
        return DaskExecutor(address=None, workers=count)
    return LocalPoolExecutor(count)


@click.command("batch")
@click.argument("archives", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option(
    "--config",
    "config_path",
    required=True,
    type=click.Path(path_type=Path),
    help="Base configuration; hydronav.toml / <mission>.hydronav.toml files merge over it.",
)
@click.option("-o", "--out", "out_dir", required=True, type=click.Path(path_type=Path))
@click.option("--workers", type=int, default=None, help="Worker processes (default: all cores).")
@click.option(
    "--dask-local", is_flag=True, help="Run on a Dask LocalCluster of --workers processes."
)
@click.option("--scheduler", default=None, help="Run on the Dask scheduler at tcp://host:port.")
@click.option("--force", is_flag=True, help="Redo every mission, also those up to date.")
@click.option("--estimator", default=None, help="Estimator name (default: hydronav reconstruct's).")
@click.option("--no-report", is_flag=True, help="Do not write each mission's report.html.")
@click.option("-q", "--quiet", is_flag=True, help="No progress display.")
@verbose_option
def batch(
    *,
    archives: tuple[Path, ...],
    config_path: Path,
    out_dir: Path,
    workers: int | None,
    dask_local: bool,
    scheduler: str | None,
    force: bool,
    estimator: str | None,
    no_report: bool,
    quiet: bool,
    verbose: int,
) -> None:
    """Reconstruct every mission found under ARCHIVES into OUT, resumably.

    Missions: ROS 1 *.bag files (split NAME_0.bag, NAME_1.bag, ... as one) and
    ROS 2 bag folders. Finished, unchanged missions are skipped on a re-run;
    failed ones are retried. See docs/batch.md.
    """
    from smoother.pipeline.registry import DEFAULT_ESTIMATOR, get_estimator

    executor = _executor(workers, dask_local, scheduler)
    name = estimator or DEFAULT_ESTIMATOR
    get_estimator(name)  # an unknown name fails before any work
    with RichBatchProgress(quiet=quiet) as progress:
        configure_logging(verbose, progress.console)
        try:
            result = run_batch(
                list(archives),
                config_path,
                out_dir,
                executor=executor,
                estimator=name,
                force=force,
                report=not no_report,
                progress=progress,
            )
        except KeyboardInterrupt:
            click.echo(
                f"hydronav: interrupted: {out_dir / 'manifest.json'} holds every finished "
                "mission; run the same command again to resume",
                err=True,
            )
            sys.exit(EXIT_INTERRUPTED)
    click.echo(
        f"{_missions(result.total)}: {result.done} done, {result.failed} failed, "
        f"{result.skipped} up to date; {out_dir / SUMMARY_FILE}",
        err=True,
    )
    if result.failed:
        sys.exit(1)
