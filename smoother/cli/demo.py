"""``hydronav demo``: the main job on a demonstration mission, for someone with only the
installed package (:func:`smoother.report.demo.run_demo`)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import click

from smoother.cli.compare import summary_line
from smoother.cli.options import (
    command_line,
    jobs_option,
    runs_option,
    stderr_console,
    verbose_option,
)
from smoother.pipeline.runs import select_runs


@click.command("demo")
@click.option(
    "-o",
    "--output",
    required=True,
    type=click.Path(path_type=Path),
    help="Output folder (must not exist, or be an earlier demo's, which is replaced).",
)
@click.option(
    "--sample",
    type=click.Path(exists=True, file_okay=False, path_type=Path),
    default=None,
    help="A folder as `hydronav simulate` writes one (make demo: data/sample/lake-transect). "
    "Default: simulate the lake-transect scenario (seed 1).",
)
@click.option(
    "--duration",
    "duration_s",
    type=click.FloatRange(min=0.0, min_open=True),
    default=None,
    help="Simulate only this many seconds (default: the whole scenario, about 220 s).",
)
@runs_option
@jobs_option(default=2)
@click.option("-q", "--quiet", is_flag=True, help="No progress bars.")
@verbose_option
@click.option("--json", "as_json", is_flag=True, help="Print metrics.json on stdout.")
def demo(
    *,
    output: Path,
    sample: Path | None,
    duration_s: float | None,
    labels: tuple[str, ...],
    jobs: int,
    quiet: bool,
    verbose: int,
    as_json: bool,
) -> None:
    """Simulate a mission (or take a sample), compare every estimator, write the report."""
    from smoother.progress import Progress
    from smoother.report.demo import REPORT, run_demo
    from smoother.report.tables import metric_rows, metrics_document

    started = time.perf_counter()
    console = stderr_console(verbose)
    with Progress(enabled=not quiet, console=console) as progress:
        content = run_demo(
            output,
            sample=sample,
            duration_s=duration_s,
            runs=select_runs(labels),
            jobs=jobs,
            progress=progress,
            command=command_line(),
        )
    if as_json:
        click.echo(json.dumps(metrics_document(content), indent=2))
        return
    for row in metric_rows(content):
        click.echo(summary_line(row))
    click.echo(f"report: {output / REPORT}  ({time.perf_counter() - started:.0f} s)")
