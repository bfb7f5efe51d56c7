"""Deliberately wrong terrain registrations, for the robustness test and the results script."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import replace

import numpy as np

from smoother.pipeline import terrain_loops
from smoother.pipeline.terrain_loops import Closure


@contextmanager
def inject_wrong_registrations(every: int = 10, push_m: float = 5.0) -> Iterator[list[int]]:
    """Within the block, every ``every``-th closure of each round (ordered by the later
    pass's keyframe) is ``push_m`` metres off along its first direction; yields the list
    of the later passes' keyframes made wrong (filled as the rounds run)."""
    honest: Callable[..., list[Closure]] = terrain_loops.closures_from_crossings
    wrong: list[int] = []

    def injected(*args: object, **kwargs: object) -> list[Closure]:
        closures = honest(*args, **kwargs)
        order = sorted(range(len(closures)), key=lambda k: closures[k].pair[1])
        for k in order[::every]:
            c = closures[k]
            push = push_m * c.closure.directions[0] / np.linalg.norm(c.closure.directions[0])
            moved = replace(c.closure, measured_n=c.closure.measured_n + push)
            closures[k] = replace(c, closure=moved)
            wrong.append(c.pair[1])
        return closures

    terrain_loops.closures_from_crossings = injected
    try:
        yield wrong
    finally:
        terrain_loops.closures_from_crossings = honest
