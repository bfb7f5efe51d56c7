"""``hydronav map RUN_DIR``: the seabed map of a reconstruction, afterwards
(:func:`smoother.pipeline.seabed.map_run_folder`)."""

from __future__ import annotations

import json
from pathlib import Path

import click

from smoother.cli.options import command_line, verbose_option


@click.command("map")
@click.argument(
    "run_dir", type=click.Path(exists=True, file_okay=False, path_type=Path), metavar="RUN_DIR"
)
@click.option(
    "--cell",
    "cell_m",
    type=click.FloatRange(min=0.05, max=100.0),
    default=1.0,
    show_default=True,
    help="Bathymetry grid cell, m.",
)
@click.option("--no-mesh", is_flag=True, help="Do not write seabed_mesh.ply.")
@click.option(
    "--no-tilt",
    is_flag=True,
    help="Place the beams with the mounting as estimated, without the DVL tilt the "
    "crossings show (docs/mapping.md).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the seabed summary as JSON.")
@verbose_option
def map_command(
    *, run_dir: Path, cell_m: float, no_mesh: bool, no_tilt: bool, as_json: bool, verbose: int
) -> None:
    """Map the seabed from the DVL's beam ranges and the trajectory in RUN_DIR.

    RUN_DIR is a folder written by hydronav reconstruct (or batch): its summary.json
    names the bags and the configuration. Adds seabed.ply, seabed_enu.ply,
    seabed_mesh.ply, bathymetry.tif (with an [origin]) or bathymetry.npz and
    seabed_report.html, and the seabed entry (crossover check, the DVL's tilt from the
    crossings) of summary.json; a smoother's DVL boresight in calibration.json is
    updated with that tilt. Needs the optional extra hydronav[3d].
    """
    from smoother.cli.options import stderr_console
    from smoother.mapping.seabed_map import MapOptions
    from smoother.pipeline.seabed import map_run_folder
    from smoother.report.content import ReportInputs
    from smoother.report.html import write_report

    stderr_console(verbose)
    run = map_run_folder(run_dir, MapOptions(cell_m=cell_m, mesh=not no_mesh, tilt=not no_tilt))
    name = run.seabed.estimator
    write_report(
        run_dir,
        {name: run.estimate},
        reference=None,
        data=run.data,
        config=run.config,
        inputs=ReportInputs.collect(run.bags, run.config.source, command=command_line()),
        seabed={name: run.seabed},
        name="seabed_report.html",
    )
    entry = run.summary["seabed"]
    if as_json:
        click.echo(json.dumps(entry, sort_keys=True, default=str))
        return
    crossovers = entry["crossovers"]
    rms = crossovers["height_rms_m"]
    click.echo(
        f"{name}: {entry['points']} seabed points, {crossovers['count']} crossings "
        f"({crossovers['determined']} offsets determined), crossover height RMS "
        f"{'n/a' if rms is None else f'{rms:.3f} m'} -> {run_dir}"
    )
