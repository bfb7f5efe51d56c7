"""The progress helper: stages, labels, timings; silent when disabled."""

from __future__ import annotations

import io

from rich.console import Console

from smoother.progress import Progress


def test_disabled_progress_draws_nothing_but_times_stages() -> None:
    with Progress(enabled=False) as progress:
        progress.stage("read", total=3)
        progress.advance(2)
        progress.update(3, 3)
        progress.stage("optimise")
        with progress.labelled("isam2"):
            progress.stage("forward", total=10)
            progress.advance()
    assert list(progress.timings) == ["read", "optimise", "isam2: forward"]
    assert all(t >= 0.0 for t in progress.timings.values())


def test_enabled_progress_writes_its_stages_to_the_console() -> None:
    out = io.StringIO()
    console = Console(file=out, force_terminal=False, width=100)
    with Progress(console=console) as progress, progress.labelled("ekf-hydro"):
        progress.stage("filter", total=4)
        progress.advance(4)
    text = out.getvalue()
    assert "ekf-hydro: filter" in text
    assert "4/4" in text
