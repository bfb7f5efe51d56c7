"""``hydronav init``: a commented configuration to start from, made from a bag
(:func:`smoother.bag.starter.starter_config`)."""

from __future__ import annotations

from pathlib import Path

import click

from smoother.cli.options import msg_dir_option
from smoother.config.packaged import packaged_vehicles_line


@click.command("init")
@click.argument("bags", nargs=-1, required=True, type=click.Path(exists=True, path_type=Path))
@click.option(
    "--vehicle",
    default=None,
    help="Start from this packaged vehicle ("
    f"{packaged_vehicles_line()}); default: a generic one with every key explained.",
)
@msg_dir_option
@click.option(
    "-o",
    "--output",
    required=True,
    type=click.Path(path_type=Path),
    help="The configuration file to write (must not exist).",
)
def init(bags: tuple[Path, ...], vehicle: str | None, msg_dir: Path | None, output: Path) -> None:
    """Write a complete, commented configuration for the mission in BAGS to OUTPUT.

    Topics as `hydronav inspect --suggest-config` detects them, sensor rates
    measured in the bags, the unit and mounting findings applied, noise
    defaults per sensor class; check-config and reconstruct accept it as it is.
    """
    from smoother.bag.starter import starter_config
    from smoother.errors import OutputError
    from smoother.output import write_text_atomic

    if output.exists():
        raise OutputError(f"{output} exists: choose another -o, or remove it first")
    if not output.absolute().parent.is_dir():
        raise OutputError(f"{output}: the folder {output.parent} does not exist: create it first")
    starter = starter_config(bags, vehicle=vehicle, msg_dir=msg_dir)
    write_text_atomic(output, starter.text)
    click.echo(f"wrote {output} ({len(starter.text.splitlines())} lines)")
    for note in starter.notes:
        click.echo(f"hydronav: check: {note}", err=True)
