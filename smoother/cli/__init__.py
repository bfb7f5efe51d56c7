"""The ``hydronav`` command line: a thin layer over library functions.

Known errors (:class:`smoother.errors.HydronavError`) print as one line on
stderr and exit with status 1; nothing else is caught, so a bug still shows
its traceback.
"""

from __future__ import annotations

import sys
from typing import Any

import click

from smoother import __version__
from smoother.errors import HydronavError


class _HydronavGroup(click.Group):
    """A click group that turns known errors into one line and exit status 1."""

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except HydronavError as err:
            click.echo(f"hydronav: error: {err}", err=True)
            sys.exit(1)


@click.group(cls=_HydronavGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="hydronav")
def main() -> None:
    """Post-mission navigation for underwater vehicles."""


def _register() -> None:
    """Attach the subcommands (each lives with the code it drives)."""
    from smoother.cli.batch import batch
    from smoother.cli.calibrate import calibrate
    from smoother.cli.check_config import check_config
    from smoother.cli.compare import compare
    from smoother.cli.demo import demo
    from smoother.cli.init import init
    from smoother.cli.inspect import inspect_command
    from smoother.cli.map import map_command
    from smoother.cli.reconstruct import reconstruct
    from smoother.cli.simulate import simulate

    main.add_command(batch)
    main.add_command(calibrate)
    main.add_command(check_config)
    main.add_command(compare)
    main.add_command(demo)
    main.add_command(init)
    main.add_command(inspect_command)
    main.add_command(map_command)
    main.add_command(reconstruct)
    main.add_command(simulate)


_register()
