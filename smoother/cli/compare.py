"""``hydronav compare``: every estimator on the same mission, metrics and one report
(:func:`smoother.report.compare.compare_mission`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from smoother.cli.options import (
    command_line,
    config_option,
    estimator_options,
    jobs_option,
    msg_dir_option,
    runs_option,
    stderr_console,
    verbose_option,
)
from smoother.estimate import EstimatorOptions
from smoother.evaluation.alignment import Alignment
from smoother.pipeline.runs import select_runs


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
    "--reference-topic",
    "reference_topic",
    default=None,
    metavar="TOPIC",
    help="A trajectory recorded in the bag (a DVL's own dead reckoning, dvl_msgs/DVLDR, or a "
    "PoseStamped) shown as one more run next to the estimators.",
)
@runs_option
@estimator_options(sensor_switches=False)
@msg_dir_option
@click.option(
    "-o",
    "--output",
    required=True,
    type=click.Path(path_type=Path),
    help="Output folder (must not exist).",
)
@jobs_option(default=1)
@click.option(
    "--no-map",
    is_flag=True,
    help="Do not map the seabed per estimator (by default each estimate is mapped when the "
    "DVL's messages carry beam ranges and hydronav[3d] is installed).",
)
@click.option("-q", "--quiet", is_flag=True, help="No progress bars and no summary table.")
@verbose_option
@click.option("--json", "as_json", is_flag=True, help="Print metrics.json on stdout.")
def compare(
    *,
    bags: tuple[Path, ...],
    config_path: Path,
    reference_path: Path | None,
    reference_topic: str | None,
    align: str | None,
    labels: tuple[str, ...],
    options: EstimatorOptions,
    msg_dir: Path | None,
    output: Path,
    jobs: int,
    no_map: bool,
    quiet: bool,
    verbose: int,
    as_json: bool,
) -> None:
    """Run every estimator on the mission in BAGS and compare them in OUTPUT.

    OUTPUT gets one folder per run (trajectory.tum, trajectory.csv,
    summary.json), metrics.json, metrics.csv and report.html, written
    atomically. When the DVL's messages carry beam ranges (and hydronav[3d] is
    installed) each run is also mapped: its seabed files, and the crossover check
    per estimator in its summary.json, metrics and the report.
    """
    from smoother.progress import Progress
    from smoother.report.compare import compare_mission
    from smoother.report.tables import metric_rows, metrics_document

    console = stderr_console(verbose)
    runs = select_runs(labels)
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
            command=command_line(),
            jobs=jobs,
            reference_topic=reference_topic,
            map_seabed=not no_map,
        )
    if as_json:
        click.echo(json.dumps(metrics_document(content), indent=2))
        return
    if quiet:
        return
    if content.inputs.reference is not None and reference_path is None:
        click.echo(f"reference: {content.inputs.reference}", err=True)
    for row in metric_rows(content):
        click.echo(summary_line(row))
    click.echo(f"report: {output / 'report.html'}")


def summary_line(row: dict[str, Any]) -> str:
    """One line of a metrics row (:func:`smoother.report.tables.metric_rows`) for the terminal."""
    name = f"{row['estimator']:<16}"
    if row["status"] != "ok":
        return f"{name} {row['status']}: {row['error']}"
    if row.get("verdict", "ok") != "ok":
        name = f"{name} [{row['verdict']}]"
    if "rms_horizontal_m" in row:
        line = (
            f"{name} horizontal RMS {row['rms_horizontal_m']:.2f} m, final "
            f"{row['final_horizontal_m']:.2f} m ({row['final_horizontal_pct_distance']:.2f} % of "
            f"{row['distance_m']:.0f} m), {row.get('run_time_s', 0.0):.1f} s"
        )
    elif "rms_distance_m" in row:
        line = f"{name} RMS distance to the path {row['rms_distance_m']:.2f} m"
    else:
        line = f"{name} final 1-sigma {row['final_sigma_horizontal_m']:.2f} m"
    return line + _crossover_part(row)


def _crossover_part(row: dict[str, Any]) -> str:
    """The crossover check of a mapped run, for its summary line ("" when not mapped)."""
    if "crossings" not in row:
        return ""
    if not row["crossings"]:
        return "; seabed mapped, no crossing"
    height, offset = row["crossover_height_rms_m"], row["crossover_offset_rms_m"]
    return (
        f"; {row['crossings']} crossings, height RMS "
        f"{'n/a' if height is None else f'{height:.3f} m'}, offset RMS "
        f"{'n/a' if offset is None else f'{offset:.2f} m'} "
        f"({row['crossings_determined']} determined)"
    )
