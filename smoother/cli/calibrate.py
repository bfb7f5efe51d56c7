"""``hydronav calibrate``: the vehicle's hydrodynamic model from missions with the DVL
(``model``: :func:`smoother.identify.run.identify_model`), and the magnetometer's hard and
soft iron from a recording that turns it (``magnetometer``)."""

from __future__ import annotations

from pathlib import Path

import click

from smoother.cli.options import command_line, config_option, stderr_console, verbose_option
from smoother.errors import OutputError
from smoother.identify import CURRENT_KNOT_S, WINDOW_S


@click.group("calibrate")
def calibrate() -> None:
    """Identify the vehicle model or the magnetometer's iron from recordings."""


@calibrate.command("model")
@click.argument("bags", nargs=-1, required=True, type=click.Path(exists=True, path_type=Path))
@config_option
@click.option(
    "--holdout",
    "holdouts",
    multiple=True,
    type=click.Path(exists=True, path_type=Path),
    help="A mission with the DVL to replay the models on, not to fit; repeatable.",
)
@click.option(
    "-o",
    "--output",
    "output",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="The identified configuration (TOML; must not exist).",
)
@click.option(
    "--report",
    "report_path",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="The fit report (HTML; default: OUTPUT with .html).",
)
@click.option(
    "--window",
    "window_s",
    type=click.FloatRange(min=0.2),
    default=WINDOW_S,
    show_default=True,
    help="Length of the impulse-balance windows, s.",
)
@click.option(
    "--current-knot",
    "current_knot_s",
    type=click.FloatRange(min=5.0),
    default=CURRENT_KNOT_S,
    show_default=True,
    help="Spacing of the water current's knots, s.",
)
@click.option("-q", "--quiet", is_flag=True, help="No progress bars or summary.")
@verbose_option
def model(
    *,
    bags: tuple[Path, ...],
    config_path: Path,
    holdouts: tuple[Path, ...],
    output: Path,
    report_path: Path | None,
    window_s: float,
    current_knot_s: float,
    quiet: bool,
    verbose: int,
) -> None:
    """Identify the hydrodynamic model from the missions in BAGS (one bag per mission, each
    with the DVL and the thruster inputs) and write the vehicle configuration OUTPUT.

    OUTPUT is CFG with the identified inertia (incl. added mass), linear and quadratic
    damping, centre of buoyancy and thruster time constant in place, each with its
    1-sigma in a comment, and a warning where two parameters are not separable on these
    data; the fit report (residuals, open-loop replays against the DVL, parameters)
    goes beside it. `hydronav reconstruct --config OUTPUT` uses it as is.
    """
    from smoother.bag import read_mission
    from smoother.config.loader import load_config
    from smoother.identify.output import format_value, write_identified
    from smoother.identify.report import write_fit_report
    from smoother.identify.run import identify_model
    from smoother.progress import Progress

    report = report_path or output.with_suffix(".html")
    for path in (output, report):
        if path.exists():
            raise OutputError(f"{path} exists already: choose another name, or remove it first")
    config = load_config(config_path)
    console = stderr_console(verbose)
    with Progress(enabled=not quiet, console=console) as progress:
        progress.stage("read", total=len(bags) + len(holdouts))
        missions = []
        for bag in (*bags, *holdouts):
            missions.append(read_mission([bag], config).data)
            progress.advance()
        result = identify_model(
            missions[: len(bags)],
            config,
            held_out=missions[len(bags) :],
            window_s=window_s,
            current_knot_s=current_knot_s,
            progress=progress,
        )
    write_identified(output, result, config_name=str(config_path))
    write_fit_report(report, result, config_name=str(config_path), command=command_line())
    for warning in result.fit.warnings:
        click.echo(f"hydronav: warning: {warning}", err=True)
    if quiet:
        return
    for e in result.fit.estimates:
        click.echo(
            f"{e.parameter.name:<24} {e.parameter.configured:>9.4g} -> "
            f"{format_value(e.value, e.sigma):<20} {e.parameter.unit:<10} {e.status.value}"
        )
    for r in result.replays:
        held = " (held out)" if r.held_out else ""
        click.echo(
            f"replay {r.source}{held}: surge RMS {r.identified.surge_rms:.3f} m/s "
            f"(configured {r.configured.surge_rms:.3f})"
        )
    click.echo(f"wrote {output} and {report}")
