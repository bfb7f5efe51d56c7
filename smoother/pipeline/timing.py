"""Wall-clock times of a run's stages, as ``summary.json`` records them (``timing_s``)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager


class StageClock:
    """Seconds spent per named stage since the clock was made, and in all (``total``)."""

    def __init__(self) -> None:
        self._started = time.perf_counter()
        self._stages: dict[str, float] = {}

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        """Time the ``with`` block as stage ``name``."""
        started = time.perf_counter()
        try:
            yield
        finally:
            self._stages[name] = time.perf_counter() - started

    def seconds(self, name: str) -> float:
        """The time of stage ``name`` (s), which must have run."""
        return self._stages[name]

    def timings(self) -> dict[str, float]:
        """Every stage's time and ``total`` (s from the clock's start to now)."""
        return {**self._stages, "total": time.perf_counter() - self._started}
