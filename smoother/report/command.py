"""``hydronav compare``: every estimator on the same mission, metrics and one report.

The bags are read once; each run of :data:`COMPARE_RUNS` (an estimator of
the registry in :mod:`smoother.reconstruct` with its options) estimates the
trajectory from the same :class:`~smoother.streams.SensorData`. A run that
fails gets its row with the error (and ``OUT/<run>/error.txt`` with the
traceback); the others still finish. ``OUT`` receives, atomically:
``<run>/trajectory.tum``, ``<run>/trajectory.csv``, ``<run>/summary.json``, the
estimator's own files in ``<run>/`` (``Estimate.files``: the smoother's causal
estimate, current, residuals, calibration), ``metrics.json``, ``metrics.csv`` and
``report.html``.

Without ``--reference``, a simulator ``truth.tum`` beside the (first) bag is
used and the report says so.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import shlex
import sys
import time
import traceback
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from smoother.cli_options import config_option, estimator_options, verbose_option
from smoother.config.model import Config
from smoother.errors import ConfigError, HydronavError
from smoother.estimate import (
    Estimate,
    EstimatorOptions,
    write_estimate_files,
    write_summary,
    write_trajectory,
)
from smoother.evaluation.alignment import Alignment
from smoother.evaluation.reference import Reference, SurveyedPath, resolve_reference
from smoother.output import write_text_atomic
from smoother.progress import Progress, configure_logging
from smoother.streams import SensorData

if TYPE_CHECKING:  # the report (matplotlib) loads only when a comparison runs
    from smoother.report.content import ReportContent

_LOG = logging.getLogger(__name__)

ERROR_TXT = "error.txt"


@dataclass(frozen=True)
class ComparedRun:
    """One run of a comparison: a label (its folder and row), a registered estimator,
    and the options that differ from the comparison's common ones (``None``: the
    estimator's default)."""

    label: str
    estimator: str
    use_dvl: bool | None = None
    use_hydro: bool | None = None

    def options(self, common: EstimatorOptions) -> EstimatorOptions:
        """``common`` with this run's own choices applied."""
        return dataclasses.replace(
            common,
            use_dvl=common.use_dvl if self.use_dvl is None else self.use_dvl,
            use_hydro=common.use_hydro if self.use_hydro is None else self.use_hydro,
        )


#: The paper's two EKFs and their RTS smoothers, and the factor-graph smoother with
#: and without the DVL and with and without the hydrodynamic surge factor.
COMPARE_RUNS: tuple[ComparedRun, ...] = (
    ComparedRun("ekf-kinematic", "ekf-kinematic"),
    ComparedRun("ekf-hydro", "ekf-hydro"),
    ComparedRun("rts-kinematic", "rts-kinematic"),
    ComparedRun("rts-hydro", "rts-hydro"),
    ComparedRun("isam2", "isam2"),
    ComparedRun("isam2-no-dvl", "isam2", use_dvl=False),
    ComparedRun("isam2-no-hydro", "isam2", use_hydro=False),
)


@dataclass(frozen=True)
class RunOutcome:
    """What one run gave: an estimate, or the error (one line) and its traceback."""

    run: ComparedRun
    options: EstimatorOptions
    estimate: Estimate | None
    error: str | None
    traceback: str | None
    run_time_s: float


def select_runs(labels: Sequence[str]) -> tuple[ComparedRun, ...]:
    """The runs named ``labels`` (all of :data:`COMPARE_RUNS` when empty), in the given order."""
    if not labels:
        return COMPARE_RUNS
    known = {run.label: run for run in COMPARE_RUNS}
    unknown = [label for label in labels if label not in known]
    if unknown:
        raise ConfigError(
            f"--estimator: unknown run {unknown[0]!r}: choose from {', '.join(known)}"
        )
    return tuple(known[label] for label in dict.fromkeys(labels))


def run_one(
    run: ComparedRun,
    data: SensorData,
    config: Config,
    common: EstimatorOptions,
    progress: Progress | None = None,
) -> RunOutcome:
    """Run one estimator; its failure (a known problem or a bug) is recorded, not raised."""
    from smoother.reconstruct import get_estimator

    options = run.options(common)
    started = time.perf_counter()
    estimate: Estimate | None = None
    error: str | None = None
    trace: str | None = None
    try:
        estimator = get_estimator(run.estimator)
        estimate = estimator(data, config, options, progress=progress)
    except HydronavError as err:
        error, trace = str(err), traceback.format_exc()
    except Exception as err:  # a failing estimator must not stop the comparison
        error, trace = f"{type(err).__name__}: {err}", traceback.format_exc()
    return RunOutcome(
        run=run,
        options=options,
        estimate=estimate,
        error=error,
        traceback=trace,
        run_time_s=time.perf_counter() - started,
    )


def run_all(
    data: SensorData,
    config: Config,
    runs: Sequence[ComparedRun],
    common: EstimatorOptions,
    progress: Progress,
    *,
    jobs: int = 1,
) -> list[RunOutcome]:
    """Run every estimator on ``data``, in order, or ``jobs`` at a time in worker processes.

    In worker processes the estimators' own stages are not shown; the bar
    counts finished runs. A worker that dies (e.g. killed for memory) fails
    its run. Outcomes are returned in the order of ``runs``.
    """
    if jobs <= 1 or len(runs) <= 1:
        outcomes = []
        for run in runs:
            with progress.labelled(run.label):
                outcomes.append(run_one(run, data, config, common, progress))
            _log_outcome(outcomes[-1])
        return outcomes
    progress.stage("estimate", total=len(runs))
    with ProcessPoolExecutor(max_workers=min(jobs, len(runs))) as pool:
        futures = {pool.submit(run_one, run, data, config, common): run for run in runs}
        done: dict[str, RunOutcome] = {}
        for future in as_completed(futures):
            run = futures[future]
            try:
                done[run.label] = future.result()
            except BrokenProcessPool as err:
                done[run.label] = RunOutcome(
                    run=run,
                    options=run.options(common),
                    estimate=None,
                    error=f"the worker process running it died ({err}): run it alone with --jobs 1",
                    traceback=None,
                    run_time_s=float("nan"),
                )
            _log_outcome(done[run.label])
            progress.advance()
    return [done[run.label] for run in runs]


def _log_outcome(outcome: RunOutcome) -> None:
    if outcome.error is None:
        _LOG.info("%s finished in %.1f s", outcome.run.label, outcome.run_time_s)
        return
    _LOG.info("%s failed after %.1f s: %s", outcome.run.label, outcome.run_time_s, outcome.error)
    _LOG.debug("%s", outcome.traceback)


def write_run(folder: Path, outcome: RunOutcome, data: SensorData, config: Config) -> None:
    """Write one run's files (trajectory, the estimator's own files, summary) into the new
    folder ``folder``."""
    from smoother.reconstruct import mission_summary

    folder.mkdir()
    if outcome.estimate is None:
        write_text_atomic(folder / ERROR_TXT, f"{outcome.error}\n\n{outcome.traceback or ''}")
        return
    estimate = outcome.estimate
    write_trajectory(folder, estimate)
    write_estimate_files(folder, estimate)
    summary: dict[str, Any] = {
        **estimate.summary,
        **mission_summary(estimate, data, config, outcome.options),
        "run": outcome.run.label,
        "estimator": outcome.run.estimator,
        "options": outcome.options.to_json(),
        "timing_s": {"total": outcome.run_time_s},
    }
    write_summary(folder, summary)


def compare_mission(
    bags: Sequence[Path],
    config_path: Path,
    out_dir: Path,
    *,
    runs: Sequence[ComparedRun] = COMPARE_RUNS,
    common: EstimatorOptions | None = None,
    reference_path: Path | None = None,
    alignment: Alignment = Alignment.NONE,
    msg_dir: Path | None = None,
    progress: Progress | None = None,
    command: str | None = None,
    jobs: int = 1,
    overwrite: bool = False,
) -> ReportContent:
    """Read, run every estimator, evaluate and write everything into ``out_dir`` (atomically).

    ``jobs`` runs that many estimators at once in worker processes (each holds
    a copy of the data); ``overwrite`` replaces an existing ``out_dir``.
    Returns the report content (metrics rows via :mod:`smoother.report.tables`).
    """
    from smoother.bag import read_mission
    from smoother.config.loader import load_config
    from smoother.output import atomic_output_dir
    from smoother.report.content import ReportInputs, build_content
    from smoother.report.html import write_report_html
    from smoother.report.tables import write_metrics

    progress = progress if progress is not None else Progress(enabled=False)
    common = common if common is not None else EstimatorOptions()
    config = load_config(config_path)
    reference, reference_note = resolve_reference(reference_path, bags)
    _check_alignment(alignment, reference)
    if reference_note is not None:
        _LOG.info("reference: %s", reference_note)
    with atomic_output_dir(out_dir, overwrite=overwrite) as staging:
        progress.stage("read", total=None)
        mission = read_mission(
            [Path(b) for b in bags], config, msg_dir=msg_dir, progress=progress.update
        )
        outcomes = run_all(mission.data, config, runs, common, progress, jobs=jobs)
        progress.stage("write", total=len(outcomes) + 1)
        for outcome in outcomes:
            write_run(staging / outcome.run.label, outcome, mission.data, config)
            progress.advance()
        content = build_content(
            {o.run.label: o.estimate for o in outcomes if o.estimate is not None},
            reference=reference,
            data=mission.data,
            config=config,
            inputs=ReportInputs.collect(
                bags, config_path, reference=reference_note, command=command
            ),
            alignment=alignment,
            failures={o.run.label: o.error for o in outcomes if o.error is not None},
            run_times_s={o.run.label: o.run_time_s for o in outcomes},
        )
        write_metrics(staging, content)
        write_report_html(staging, content)
        progress.advance()
    return content


def _check_alignment(alignment: Alignment, reference: Reference | None) -> None:
    if alignment is Alignment.NONE:
        return
    if reference is None:
        raise HydronavError(
            "--align needs a reference: give --reference FILE (no truth.tum beside the bag)"
        )
    if isinstance(reference, SurveyedPath):
        raise HydronavError(
            f"--align needs a timed reference; {reference.description} is an untimed path: "
            "drop --align or give a TUM trajectory"
        )


@click.command("compare")
@click.argument("bags", nargs=-1, required=True, type=click.Path(exists=True, path_type=Path))
@config_option
@click.option(
    "--reference",
    "reference_path",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    default=None,
    help="Reference: a TUM trajectory, a truth.csv, or a CSV of north,east[,down] path "
    "points. Default: the simulator's truth.tum beside the bag, if there is one.",
)
@click.option(
    "--align",
    type=click.Choice([a.value for a in Alignment if a is not Alignment.NONE]),
    is_flag=False,
    flag_value=Alignment.SE3.value,
    default=None,
    help="Align each estimate onto the reference before the metrics: se3 (--align alone) "
    "or yaw (heading and translation). Default: no alignment (the start is known).",
)
@click.option(
    "--estimator",
    "labels",
    multiple=True,
    metavar="RUN",
    help=f"Only these runs (repeatable): {', '.join(r.label for r in COMPARE_RUNS)}.",
)
@estimator_options(sensor_switches=False)
@click.option(
    "--msg-dir",
    type=click.Path(exists=True, file_okay=False, path_type=Path),
    default=None,
    help="Folder of <package>/msg/<Name>.msg definitions for custom types the bags lack.",
)
@click.option(
    "-o",
    "--output",
    required=True,
    type=click.Path(path_type=Path),
    help="Output folder (must not exist).",
)
@click.option(
    "-j",
    "--jobs",
    type=click.IntRange(min=1),
    default=1,
    show_default=True,
    help="Run this many estimators at once, in worker processes (memory grows with it).",
)
@click.option("-q", "--quiet", is_flag=True, help="No progress bars and no summary table.")
@verbose_option
@click.option("--json", "as_json", is_flag=True, help="Print metrics.json on stdout.")
def compare(
    *,
    bags: tuple[Path, ...],
    config_path: Path,
    reference_path: Path | None,
    align: str | None,
    labels: tuple[str, ...],
    options: EstimatorOptions,
    msg_dir: Path | None,
    output: Path,
    jobs: int,
    quiet: bool,
    verbose: int,
    as_json: bool,
) -> None:
    """Run every estimator on the mission in BAGS and compare them in OUTPUT.

    OUTPUT gets one folder per run (trajectory.tum, trajectory.csv,
    summary.json), metrics.json, metrics.csv and report.html, written
    atomically.
    """
    from rich.console import Console

    from smoother.report.tables import metric_rows, metrics_document

    console = Console(stderr=True)
    configure_logging(verbose, console)
    runs = select_runs(labels)
    command = shlex.join(["hydronav", *sys.argv[1:]]) if sys.argv[1:] else None
    with Progress(enabled=not quiet, console=console) as progress:
        content = compare_mission(
            bags,
            config_path,
            output,
            runs=runs,
            common=options,
            reference_path=reference_path,
            alignment=Alignment(align) if align else Alignment.NONE,
            msg_dir=msg_dir,
            progress=progress,
            command=command,
            jobs=jobs,
        )
    if as_json:
        click.echo(json.dumps(metrics_document(content), indent=2))
        return
    if quiet:
        return
    if content.inputs.reference is not None and reference_path is None:
        click.echo(f"reference: {content.inputs.reference}", err=True)
    for row in metric_rows(content):
        click.echo(_summary_line(row))
    click.echo(f"report: {output / 'report.html'}")


def _summary_line(row: dict[str, Any]) -> str:
    name = f"{row['estimator']:<16}"
    if row["status"] != "ok":
        return f"{name} {row['status']}: {row['error']}"
    if "rms_horizontal_m" in row:
        return (
            f"{name} horizontal RMS {row['rms_horizontal_m']:.2f} m, final "
            f"{row['final_horizontal_m']:.2f} m ({row['final_horizontal_pct_distance']:.2f} % of "
            f"{row['distance_m']:.0f} m), {row.get('run_time_s', 0.0):.1f} s"
        )
    if "rms_distance_m" in row:
        return f"{name} RMS distance to the path {row['rms_distance_m']:.2f} m"
    return f"{name} final 1-sigma {row['final_sigma_horizontal_m']:.2f} m"
