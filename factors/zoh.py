"""Zero-order-hold windows of sampled signals between two keyframe times.

A sample ``k`` taken at ``t_k`` holds its value over ``[t_k, t_{k+1})``; the
last sample holds until the window ends. The window ``[t_start, t_end)`` is
covered by the sample holding at ``t_start`` (split at ``t_start``), the
samples inside, and the last one split at ``t_end``. Consecutive windows that
share a keyframe time therefore cover every instant exactly once. Times are
integer nanoseconds; durations are seconds computed from nanosecond
differences.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from factors._linalg import FloatArray


class HoldWindow(NamedTuple):
    """Which samples hold inside a window, and for how long.

    ``first:stop`` slices the sample arrays; ``durations_s[k]`` (s) is how long
    sample ``first + k`` holds inside the window; they sum to the window length.
    """

    first: int
    stop: int
    durations_s: FloatArray


def hold_window(t_ns: NDArray[np.int64], t_start_ns: int, t_end_ns: int) -> HoldWindow:
    """The samples of ``t_ns`` (sorted int64 ns) that hold over ``[t_start_ns, t_end_ns)``.

    Raises ValueError if the window is empty, starts before the first sample,
    or the timestamps inside it are not strictly increasing. Only the window is
    inspected, so a whole-mission array costs ``O(log N + window)``.
    """
    times = np.asarray(t_ns)
    if times.ndim != 1 or not np.issubdtype(times.dtype, np.integer):
        raise ValueError(f"sample times must be a 1-D integer (ns) array, got {times.dtype}")
    start, end = int(t_start_ns), int(t_end_ns)
    if end <= start:
        raise ValueError(f"window end {end} ns must be after its start {start} ns")
    first = int(np.searchsorted(times, start, side="right")) - 1
    if first < 0:
        raise ValueError(
            f"no sample holds at the window start {start} ns: the first sample is at "
            f"{int(times[0]) if times.size else 'none'} ns"
        )
    stop = int(np.searchsorted(times, end, side="left"))
    edges = np.empty(stop - first + 1, dtype=np.int64)
    edges[0] = start
    edges[1:-1] = times[first + 1 : stop]
    edges[-1] = end
    steps_ns = np.diff(edges)
    if np.any(steps_ns <= 0):
        raise ValueError(f"sample times between {start} and {end} ns are not strictly increasing")
    return HoldWindow(first, stop, steps_ns.astype(np.float64) * 1e-9)
