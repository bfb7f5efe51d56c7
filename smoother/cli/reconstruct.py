"""``hydronav reconstruct``: one mission's bags -> a trajectory with uncertainty
(:func:`smoother.pipeline.reconstruct.reconstruct_mission`)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from smoother.cli.options import (
    command_line,
    config_option,
    estimator_options,
    stderr_console,
    verbose_option,
)
from smoother.estimate import EstimatorOptions
from smoother.evaluation.verdict import Status
from smoother.pipeline.registry import DEFAULT_ESTIMATOR, USES_MODEL_CALIBRATION, get_estimator


@click.command("reconstruct")
@click.argument("bags", nargs=-1, required=True, type=click.Path(exists=True, path_type=Path))
@config_option
@click.option(
    "--estimator",
    default=None,
    help=f"One of the registered estimators (default {DEFAULT_ESTIMATOR}).",
)
@estimator_options(sensor_switches=True)
@click.option("--no-report", is_flag=True, help="Do not write report.html.")
@click.option(
    "--map",
    "seabed",
    is_flag=True,
    help="Map the seabed from the DVL's beam ranges (needs the extra hydronav[3d]).",
)
@click.option(
    "--terrain-loops",
    is_flag=True,
    help="Close loops on the terrain: the crossovers of the seabed map (DVL beam ranges) "
    "become smoother factors, in rounds until they agree (isam2; docs/terrain-loops.md).",
)
@click.option(
    "-o",
    "--output",
    "output",
    required=True,
    type=click.Path(path_type=Path),
    help="Output folder (must not exist).",
)
@click.option("-q", "--quiet", is_flag=True, help="No progress bars.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON on stdout.")
@click.option(
    "--adapt-noise",
    is_flag=True,
    help="Scale the configured noise to fit the recording (the IMU's from its samples, the "
    "aiding sensors' from the residuals) and run again; the scales go to summary.json.",
)
@click.option(
    "--strict",
    is_flag=True,
    help="Exit with status 1 when the verdict is suspect or failed (the outputs are kept).",
)
@verbose_option
def reconstruct(
    *,
    bags: tuple[Path, ...],
    config_path: Path,
    estimator: str | None,
    options: EstimatorOptions,
    no_report: bool,
    seabed: bool,
    terrain_loops: bool,
    output: Path,
    quiet: bool,
    as_json: bool,
    adapt_noise: bool,
    strict: bool,
    verbose: int,
) -> None:
    """Estimate the trajectory of the mission in BAGS and write it to OUTPUT.

    OUTPUT gets trajectory.tum, trajectory.csv, the estimator's own files (the
    smoother's causal estimate, current, residuals, calibration), summary.json
    and report.html, written atomically (nothing is left behind if the run
    fails); with --map the seabed map too (docs/mapping.md), with --terrain-loops the
    smoother closes loops on the seabed's crossovers (docs/terrain-loops.md). A result that
    disagrees with its own sensors prints one line per reason on stderr
    (summary.json: verdict); --strict makes that exit status 1.
    """
    from smoother.bag.findings import repairs_line
    from smoother.config.loader import load_config
    from smoother.mapping.seabed_map import MapOptions
    from smoother.output import atomic_output_dir
    from smoother.pipeline.reconstruct import reconstruct_mission
    from smoother.progress import Progress
    from smoother.report.mission import MissionReport

    name = estimator or DEFAULT_ESTIMATOR
    get_estimator(name)  # unknown names fail before any work
    config = load_config(config_path)
    if options.model_calibration is not None and name not in USES_MODEL_CALIBRATION:
        users = ", ".join(sorted(USES_MODEL_CALIBRATION))
        click.echo(f"note: {name} does not use --calibration (only {users} does)", err=True)
    loops = None
    if terrain_loops:
        from smoother.pipeline.terrain_loops import TerrainLoopOptions

        loops = TerrainLoopOptions()
    console = stderr_console(verbose)
    with (
        Progress(enabled=not quiet, console=console) as progress,
        atomic_output_dir(output) as staging,
    ):
        result = reconstruct_mission(
            bags,
            config,
            name,
            staging,
            options=options,
            progress=progress,
            report=None if no_report else MissionReport(command=command_line()),
            adapt_noise=adapt_noise,
            seabed=MapOptions() if seabed else None,
            terrain_loops=loops,
        )
    summary = result.summary
    if repairs := repairs_line(summary["repairs"]):
        click.echo(repairs, err=True)
    if as_json:
        click.echo(json.dumps(summary, sort_keys=True, default=str))
    elif not quiet:
        sigma = summary.get("final_position_sigma_m")
        click.echo(
            f"{name}: {summary['duration_s']:.1f} s, {summary['distance_m']:.1f} m travelled, "
            f"final horizontal sigma {'n/a' if sigma is None else f'{sigma:.2f} m'} -> {output}"
        )
    for reason in result.verdict.reasons:
        click.echo(f"hydronav: {reason.line()}", err=True)
    if result.verdict.status is not Status.OK:
        click.echo(
            f"hydronav: verdict {result.verdict.status.value}: the result disagrees with its own "
            f"sensors (reasons above; {output / 'summary.json'})",
            err=True,
        )
        if strict:
            sys.exit(1)
