"""``hydronav calibrate``: the vehicle's hydrodynamic model from missions with the DVL
(``model``: :func:`smoother.identify.run.identify_model`), and the magnetometer's hard and
soft iron from a recording that turns it (``magnetometer``)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import click

from smoother.cli.options import command_line, config_option, stderr_console, verbose_option
from smoother.errors import OutputError
from smoother.identify import CURRENT_KNOT_S, WINDOW_S

if TYPE_CHECKING:
    from smoother.identify.mag_alignment import Misalignment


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


@calibrate.command("magnetometer")
@click.argument("bags", nargs=-1, required=True, type=click.Path(exists=True, path_type=Path))
@click.option(
    "--config",
    "config_path",
    required=True,
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="Configuration with [sensors.magnetometer] and [topics.magnetometer] (a whole "
    "configuration, or just those).",
)
@click.option(
    "-o",
    "--output",
    "output",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the calibrated configuration here (must not exist) instead of into CFG.",
)
@click.option("-q", "--quiet", is_flag=True, help="Only the one-line result.")
def magnetometer(
    *, bags: tuple[Path, ...], config_path: Path, output: Path | None, quiet: bool
) -> None:
    """Fit the magnetometer's hard and soft iron (and, with the IMU in the recording, its
    misalignment to the IMU) from BAGS, one recording that turns it, and write them into
    CFG (or OUTPUT).

    The fit is an ellipsoid constrained to the configured field's magnitude; with too
    little of the sphere covered it fits what the attitudes determine (the hard iron only,
    or the horizontal components) and says so in one line.
    """
    from smoother.config.magnetometer import load_magnetometer_config
    from smoother.identify.magnetometer_run import calibrate_magnetometer, write_calibrated

    if output is not None and output.exists():
        raise OutputError(f"{output} exists already: choose another -o, or remove it first")
    result = calibrate_magnetometer(bags, load_magnetometer_config(config_path))
    iron = result.iron
    target = output or config_path
    write_calibrated(target, result)
    click.echo(iron.message())
    if quiet:
        return
    click.echo(
        f"{iron.norm_name} spread {100.0 * iron.spread_before:.2f} % before, "
        f"{100.0 * iron.spread_after:.2f} % after (mean {1e6 * iron.mean_norm_after:.2f} uT, "
        f"configured {1e6 * iron.expected_norm:.2f} uT, {iron.samples} samples)"
    )
    hard = ", ".join(f"{1e6 * v:.3f}" for v in iron.hard_iron)
    click.echo(f"hard iron [{hard}] uT; soft iron {iron.soft_iron.round(4).tolist()}")
    click.echo(_misalignment_line(result.misalignment))
    click.echo(f"wrote {target}")


def _misalignment_line(misalignment: Misalignment | None) -> str:
    if misalignment is None:
        return "misalignment to the IMU: not fitted (no IMU in the recording, or one axis only)"
    degrees = ", ".join(f"{math.degrees(a):+.2f}" for a in misalignment.phi)
    sigma = ", ".join(f"{math.degrees(s):.2f}" for s in misalignment.sigma)
    if not misalignment.determined:
        return f"misalignment to the IMU: not determined (1-sigma {sigma} deg): kept as configured"
    return f"misalignment to the IMU: {degrees} deg (1-sigma {sigma}), written into the mounting"
