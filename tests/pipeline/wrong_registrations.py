"""Deliberately wrong terrain registrations, for the robustness test and the results script.

A closure is made wrong by :func:`is_wrong`: a hash of its keyframes in 40-keyframe bins
(about 10 s), so that about one in ten crossings is wrong and the same crossings stay
wrong from round to round (a keyframe moves by one or two between rounds)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import replace

import numpy as np

from smoother.pipeline import terrain_loops
from smoother.pipeline.terrain_loops import Closure

_BIN = 40


def is_wrong(pair: tuple[int, int], every: int = 10) -> bool:
    """Whether the closure between keyframes ``pair`` is made wrong."""
    a, b = pair
    return (a // _BIN * 7919 + b // _BIN * 104729) % every == 0


@contextmanager
def inject_wrong_registrations(push_m: float | None = 5.0) -> Iterator[None]:
    """Within the block, the closures :func:`is_wrong` picks are ``push_m`` metres off
    along their first direction (``None``: left out, the reference of the same survey
    without those crossings)."""
    honest: Callable[..., list[Closure]] = terrain_loops.closures_from_crossings

    def injected(*args: object, **kwargs: object) -> list[Closure]:
        closures = honest(*args, **kwargs)
        if push_m is None:
            return [c for c in closures if not is_wrong(c.pair)]
        for k, c in enumerate(closures):
            if is_wrong(c.pair):
                push = push_m * c.closure.directions[0] / np.linalg.norm(c.closure.directions[0])
                moved = replace(c.closure, measured_n=c.closure.measured_n + push)
                closures[k] = replace(c, closure=moved)
        return closures

    terrain_loops.closures_from_crossings = injected
    try:
        yield
    finally:
        terrain_loops.closures_from_crossings = honest
