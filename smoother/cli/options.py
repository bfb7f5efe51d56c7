"""Options and helpers shared by the commands; the estimator options of ``hydronav
reconstruct`` and ``hydronav compare``.

:func:`estimator_options` declares them on a click command and hands the
command one :class:`~smoother.estimate.EstimatorOptions` as its ``options``
argument (built by :func:`build_estimator_options`):

- ``--extended``: EKFs add IMU bias states and innovation gating;
- ``--dvl/--no-dvl``, ``--hydro/--no-hydro`` (only with ``sensor_switches``; a
  comparison sets them per run): fuse the DVL, use the hydrodynamic model;
- ``--no-mag``: do not fuse the magnetometer;
- ``--dvl-outage START:END`` (repeatable, seconds from the mission start,
  :func:`parse_outage`);
- ``--rate HZ``: trajectory output rate;
- ``--calibration FILE``: a ``calibration.json`` of an earlier run with the DVL;
  the smoother starts from its model scales.

:data:`config_option` is their ``--config``, :data:`verbose_option` the ``-v`` of every
long-running command; :func:`stderr_console` the console its progress and logs go to,
:func:`stdout_console` the console of a command's tables, and :func:`command_line` the
command line a report names as its origin.
"""

from __future__ import annotations

import functools
import shlex
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import click

from smoother.calibration import read_calibration
from smoother.estimate import EstimatorOptions
from smoother.pipeline.runs import COMPARE_RUNS

if TYPE_CHECKING:
    from rich.console import Console

CommandFunction = TypeVar("CommandFunction", bound=Callable[..., Any])

#: ``--config CFG`` of the commands that estimate; the command receives ``config_path``.
config_option = click.option(
    "--config",
    "config_path",
    required=True,
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="Vehicle, sensor and topic configuration (TOML).",
)

#: ``--msg-dir DIR`` of the commands that read bags; the command receives ``msg_dir``.
msg_dir_option = click.option(
    "--msg-dir",
    type=click.Path(exists=True, file_okay=False, path_type=Path),
    default=None,
    help="Folder of <package>/msg/<Name>.msg definitions for custom types the bags lack.",
)

#: ``--estimator RUN`` (repeatable) of the commands that compare runs; the command
#: receives ``labels``.
runs_option = click.option(
    "--estimator",
    "labels",
    multiple=True,
    metavar="RUN",
    help=f"Only these runs (repeatable): {', '.join(r.label for r in COMPARE_RUNS)}.",
)


def jobs_option(default: int) -> Callable[[CommandFunction], CommandFunction]:
    """``-j/--jobs N``: estimators run at once in worker processes; the command receives
    ``jobs``."""
    return click.option(
        "-j",
        "--jobs",
        type=click.IntRange(min=1),
        default=default,
        show_default=True,
        help="Run this many estimators at once, in worker processes (memory grows with it).",
    )


#: ``-v`` logs stages and choices made, ``-vv`` debug
#: (:func:`smoother.progress.configure_logging`); the command receives ``verbose``.
verbose_option = click.option(
    "-v", "--verbose", count=True, help="Log stages and choices (-vv: debug)."
)


def stderr_console(verbose: int) -> Console:
    """A console on stderr, with logging configured for ``-v`` counted ``verbose`` times."""
    from rich.console import Console

    from smoother.progress import configure_logging

    console = Console(stderr=True)
    configure_logging(verbose, console)
    return console


#: Columns of a console without a terminal (a pipe, a CI log): wide enough for every
#: table to keep its columns whole.
UNBOUNDED_WIDTH = 1000


def stdout_console() -> Console:
    """A console on stdout: the terminal's width, or :data:`UNBOUNDED_WIDTH` with no terminal
    (so a table in a pipe or a log is never cut to 80 columns)."""
    from rich.console import Console

    console = Console()
    return console if console.is_terminal else Console(width=UNBOUNDED_WIDTH)


def command_line() -> str | None:
    """``hydronav`` and this process's arguments, shell-quoted (``None`` without arguments)."""
    return shlex.join(["hydronav", *sys.argv[1:]]) if sys.argv[1:] else None


def parse_outage(text: str) -> tuple[float, float]:
    """``START:END`` (seconds from the mission start, 0 <= START < END) -> (start, end)."""
    start, sep, end = text.partition(":")
    try:
        if not sep:
            raise ValueError
        window = (float(start), float(end))
    except ValueError as err:
        raise click.BadParameter(f"{text!r}: give START:END in seconds, e.g. 300:420") from err
    if not window[1] > window[0] >= 0.0:
        raise click.BadParameter(f"{text!r}: need 0 <= START < END")
    return window


def build_estimator_options(
    *,
    extended: bool = False,
    use_dvl: bool | None = None,
    use_hydro: bool | None = None,
    no_mag: bool = False,
    dvl_outages_s: tuple[tuple[float, float], ...] = (),
    output_rate_hz: float | None = 10.0,
    calibration_path: Path | None = None,
) -> EstimatorOptions:
    """The options the command line asked for (the calibration file read).

    A bad calibration file is a one-line :class:`~smoother.errors.ConfigError`
    naming the file and the key.
    """
    return EstimatorOptions(
        extended=extended,
        use_dvl=use_dvl,
        use_hydro=use_hydro,
        use_mag=not no_mag,
        dvl_outages_s=dvl_outages_s,
        output_rate_hz=output_rate_hz,
        model_calibration=None if calibration_path is None else read_calibration(calibration_path),
    )


def _parse_outages(
    _context: click.Context, _parameter: click.Parameter, values: tuple[str, ...]
) -> tuple[tuple[float, float], ...]:
    return tuple(parse_outage(v) for v in values)


def estimator_options(
    *, sensor_switches: bool = True
) -> Callable[[CommandFunction], CommandFunction]:
    """Declare the shared options on a command; it receives them as ``options``."""
    declarations = [
        click.option(
            "--extended", is_flag=True, help="EKFs: add IMU bias states and innovation gating."
        ),
        click.option("--no-mag", is_flag=True, help="Do not fuse the magnetometer."),
        click.option(
            "--dvl-outage",
            "dvl_outages_s",
            multiple=True,
            metavar="START:END",
            callback=_parse_outages,
            help="Ignore DVL reports in this window (s from the start); repeatable.",
        ),
        click.option(
            "--rate",
            "output_rate_hz",
            type=click.FloatRange(min=0.0, min_open=True),
            default=10.0,
            show_default=True,
            help="Trajectory output rate, Hz.",
        ),
        click.option(
            "--calibration",
            "calibration_path",
            type=click.Path(exists=True, dir_okay=False, path_type=Path),
            default=None,
            help="calibration.json of an earlier run with the DVL: the smoother starts from its "
            "model scales (the EKFs do not use it).",
        ),
    ]
    if sensor_switches:
        declarations[1:1] = [
            click.option(
                "--dvl/--no-dvl",
                "use_dvl",
                default=None,
                help="Fuse the DVL (default: the estimator's).",
            ),
            click.option(
                "--hydro/--no-hydro",
                "use_hydro",
                default=None,
                help="Use the hydrodynamic model (default: the estimator's).",
            ),
        ]
    names = ("extended", "use_dvl", "use_hydro", "no_mag", "dvl_outages_s", "output_rate_hz")

    def decorate(command: CommandFunction) -> CommandFunction:
        @functools.wraps(command)
        def with_options(**kwargs: Any) -> Any:
            chosen = {name: kwargs.pop(name) for name in names if name in kwargs}
            calibration_path = kwargs.pop("calibration_path")
            options = build_estimator_options(calibration_path=calibration_path, **chosen)
            return command(options=options, **kwargs)

        wrapped: Any = with_options
        for declaration in reversed(declarations):
            wrapped = declaration(wrapped)
        result: CommandFunction = wrapped
        return result

    return decorate
