"""Progress of long runs, stage by stage (read, build, optimise, write), and logging set-up.

An estimator or command announces stages and advances within them::

    with Progress(enabled=not quiet) as progress:
        progress.stage("read", total=n_bags)
        for bag in bags:
            ...
            progress.advance()
        progress.stage("optimise", total=n_keyframes)
        ...

Bars go to stderr (stdout stays free for ``--json`` summaries). A disabled
:class:`Progress` (``-q``: ``Progress(enabled=False)``) draws nothing, so library code can
always call it. Each stage's wall time is kept in :attr:`Progress.timings`
(seconds) for summaries; with ``-v`` every stage start and end is also logged.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator
from contextlib import contextmanager
from types import TracebackType

from rich.console import Console
from rich.logging import RichHandler
from rich.progress import (
    BarColumn,
    ProgressColumn,
    Task,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.progress import Progress as RichProgress
from rich.text import Text

_LOG = logging.getLogger(__name__)


class Progress:
    """Per-stage progress bars; a no-op when ``enabled`` is false.

    ``stage(name, total)`` closes the running stage (its bar is completed) and
    opens the next; ``advance(n)`` moves the running stage's bar, ``update``
    sets it (for callbacks that report ``done, total``). ``total=None`` shows an
    indeterminate bar. Inside ``with progress.labelled("isam2"):`` stage names
    are shown and timed as ``isam2: forward`` (one command running several
    estimators). Usable without ``with`` (then :meth:`close` ends it), but the
    context form always restores the terminal.
    """

    def __init__(self, *, enabled: bool = True, console: Console | None = None) -> None:
        self.enabled = enabled
        self.timings: dict[str, float] = {}
        self._bars: RichProgress | None = None
        self._console = console
        self._task: TaskID | None = None
        self._stage: str | None = None
        self._stage_start = 0.0
        self._label: str | None = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    def stage(self, name: str, total: int | None = None) -> None:
        """Start stage ``name`` with ``total`` steps (``None``: unknown)."""
        self._finish_stage()
        if self._label is not None:
            name = f"{self._label}: {name}"
        self._stage = name
        self._stage_start = time.perf_counter()
        _LOG.info("stage %s started%s", name, "" if total is None else f" ({total} steps)")
        if not self.enabled:
            return
        if self._bars is None:
            self._bars = RichProgress(
                TextColumn("{task.description:<24}"),
                BarColumn(),
                _StepsColumn(),
                TimeElapsedColumn(),
                TimeRemainingColumn(),
                console=self._console or Console(stderr=True),
                transient=False,
            )
            self._bars.start()
        self._task = self._bars.add_task(name, total=total, counted=total is not None)

    def advance(self, n: int = 1) -> None:
        """Advance the running stage by ``n`` steps."""
        if self._bars is not None and self._task is not None:
            self._bars.advance(self._task, n)

    def update(self, completed: int, total: int | None = None) -> None:
        """Set the running stage's progress to ``completed`` of ``total`` steps."""
        if self._bars is not None and self._task is not None:
            self._bars.update(
                self._task, completed=completed, total=total, counted=total is not None
            )

    @contextmanager
    def labelled(self, label: str) -> Iterator[Progress]:
        """Prefix the names of the stages started inside the block with ``label``."""
        outer = self._label
        self._label = label if outer is None else f"{outer}: {label}"
        try:
            yield self
        finally:
            self._finish_stage()
            self._label = outer

    def close(self) -> None:
        """End the running stage and stop drawing."""
        self._finish_stage()
        if self._bars is not None:
            self._bars.stop()
            self._bars = None

    def _finish_stage(self) -> None:
        if self._stage is None:
            return
        elapsed = time.perf_counter() - self._stage_start
        self.timings[self._stage] = self.timings.get(self._stage, 0.0) + elapsed
        _LOG.info("stage %s done in %.2f s", self._stage, elapsed)
        if self._bars is not None and self._task is not None:
            task = next(t for t in self._bars.tasks if t.id == self._task)
            final = max(task.completed, 1.0) if task.total is None else task.total
            self._bars.update(self._task, total=final, completed=final)
        self._stage = None
        self._task = None


class _StepsColumn(ProgressColumn):
    """``done/total`` for stages with a known number of steps, nothing otherwise."""

    def render(self, task: Task) -> Text:
        if not task.fields.get("counted", False) or task.total is None:
            return Text("")
        return Text(f"{task.completed:.0f}/{task.total:.0f}", style="progress.download")


def configure_logging(verbose: int, console: Console | None = None) -> None:
    """``-v`` logs INFO (stage timings, choices made), ``-vv`` DEBUG, to stderr via rich.

    Pass the :class:`Progress`'s ``console`` so that log lines print above the bars.
    """
    if verbose <= 0:
        return
    level = logging.INFO if verbose == 1 else logging.DEBUG
    handler = RichHandler(
        console=console or Console(stderr=True), show_path=False, rich_tracebacks=False
    )
    for name in ("smoother", "factors"):
        logger = logging.getLogger(name)
        logger.handlers[:] = [handler]
        logger.setLevel(level)
