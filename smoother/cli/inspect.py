"""``hydronav inspect``: topics, rates, time span, gaps and findings of bags.

A rich table for people, ``--json`` for machines, ``--suggest-config`` for a
``[topics]`` section to paste into a configuration.
"""

from __future__ import annotations

import json
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING

import click

if TYPE_CHECKING:
    from smoother.bag.inspect import InspectionResult

_DECISION_STYLE = {
    "keep": "dim",
    "repair": "yellow",
    "drop": "yellow",
    "flag": "cyan",
    "fail": "bold red",
}


@click.command("inspect")
@click.argument("bags", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option(
    "--config",
    "config_path",
    type=click.Path(path_type=Path),
    help="Configuration whose [topics] are checked (default: detect them).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
@click.option(
    "--suggest-config", is_flag=True, help="Print a [topics] section for these bags as TOML."
)
@click.option(
    "--msg-dir",
    type=click.Path(path_type=Path),
    help="Folder of custom message definitions: DIR/<package>/msg/<Name>.msg.",
)
def inspect_command(
    bags: tuple[Path, ...],
    config_path: Path | None,
    as_json: bool,
    suggest_config: bool,
    msg_dir: Path | None,
) -> None:
    """Show what BAGS (one mission: a .bag, a ROS 2 folder, or split parts) hold."""
    from smoother.bag.inspect import inspect_bags
    from smoother.config.loader import load_config

    config = load_config(config_path) if config_path is not None else None
    result = inspect_bags(bags, config=config, msg_dir=msg_dir)
    if suggest_config:
        click.echo(result.suggested_toml, nl=False)
    elif as_json:
        click.echo(json.dumps(result.to_json(), indent=2, allow_nan=False))
    else:
        _print(result)


def _print(result: InspectionResult) -> None:
    from rich.markup import escape
    from rich.table import Table

    from smoother.cli.options import stdout_console

    console = stdout_console()
    start = datetime.fromtimestamp(result.start_ns * 1e-9, tz=UTC)
    console.print(
        f"[bold]{escape(', '.join(map(str, result.paths)))}[/] ({result.storage}): "
        f"{result.message_count} messages, {result.duration_s:.1f} s from "
        f"{start:%Y-%m-%d %H:%M:%S} UTC"
    )
    topics = Table("topic", "type", "messages", "mean Hz", "role", title="topics")
    for t in result.topics:
        topics.add_row(
            escape(t.topic), t.msgtype, str(t.count), f"{t.mean_rate_hz:.2f}", t.role or ""
        )
    console.print(topics)
    streams = Table(
        "role",
        "topic",
        "samples",
        "invalid",
        "rate Hz",
        "span s",
        "stamp",
        "latency ms",
        "gaps",
        "longest gap s",
        title=f"navigation streams ({result.mapping_from} topics)",
    )
    clock_offset_s = result.header_clock_offset_s
    for s in result.report.topics:
        other_clock = clock_offset_s is not None and s.stamp == "header"
        streams.add_row(
            s.role,
            s.topic,
            str(s.samples),
            str(s.invalid) if s.role == "dvl" else "",
            f"{s.rate_hz:.2f}",
            f"{s.span_s:.1f}",
            s.stamp,
            "" if s.latency_s != s.latency_s or other_clock else f"{s.latency_s * 1e3:.1f}",
            str(s.gap_count),
            f"{s.gaps[0].duration_ns * 1e-9:.3f}" if s.gaps else "",
        )
    console.print(streams)
    if clock_offset_s is not None:
        console.print(
            f"header clock differs from the recorder by {time_difference(clock_offset_s)}: "
            "the header stamps are the time base, no latency is shown"
        )
    for role, others in result.passed_over.items():
        console.print(f"[bold]{role}[/]: passed over " + escape("; ".join(others)))
    if result.report.findings:
        findings = Table("decision", "check", "count", "finding", title="findings")
        for f in result.report.findings:
            style = _DECISION_STYLE[f.decision.value]
            findings.add_row(
                f"[{style}]{f.decision.value}[/]", f.check.value, str(f.count), escape(f.message)
            )
        console.print(findings)
    else:
        console.print("no findings")
    verdict = (
        "[green]navigable[/]"
        if result.navigable
        else f"[bold red]not navigable[/]: {len(result.report.failures)} failing finding(s)"
    )
    console.print(verdict)


def time_difference(seconds: float) -> str:
    """``seconds`` (recorder minus header clock) in words: ``51.2 years (recorder ahead,
    1616604581.8 s)``."""
    size = abs(seconds)
    ahead = "recorder ahead" if seconds > 0 else "header clock ahead"
    for unit, length in (("years", 365.25 * 86400), ("days", 86400.0), ("h", 3600.0)):
        if size >= length:
            return f"{size / length:.1f} {unit} ({ahead}, {seconds:.1f} s)"
    return f"{seconds:.1f} s"
